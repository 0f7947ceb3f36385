"""Run by Blender's own Python (tests/test_export_blender.py): import one exported file into a fresh scene and
print where its links are at some frames.

It imports nothing of the workbench (Blender's interpreter has bpy and numpy<2, not the workbench). The request
comes on stdin as JSON, ``{"format": "glb" | "bvh", "file": ..., "fps": ..., "frames": [...], "names": [...]}``;
the answer is the last line on stdout, ``PROBE {"frame": {"name": [x, y, z]}}`` in Blender's world (m):

* GLB: ``bpy.ops.import_scene.gltf`` with its defaults, the scene's frame rate set to ``fps`` first (sample k of
  the file is then frame k); a node's position is its object's ``matrix_world`` translation.
* BVH: ``bpy.ops.import_anim.bvh`` with its defaults (forward -Z, up Y, scale 1), ``frame_start=1`` (frame k of
  the file is scene frame 1 + k); a link's position is its pose bone's head in the world.
"""

import json
import sys

import bpy


def main() -> None:
    request = json.loads(sys.stdin.read())
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = int(request["fps"]), 1.0
    if request["format"] == "glb":
        bpy.ops.import_scene.gltf(filepath=request["file"])
        objects = bpy.data.objects
        where = lambda name: objects[name].matrix_world.translation  # noqa: E731
    else:
        bpy.ops.import_anim.bvh(filepath=request["file"], frame_start=1)
        (armature,) = [o for o in bpy.data.objects if o.type == "ARMATURE"]
        where = lambda name: armature.matrix_world @ armature.pose.bones[name].head  # noqa: E731
    answer = {}
    for frame in request["frames"]:
        scene.frame_set(int(frame))
        answer[str(frame)] = {name: list(where(name)) for name in request["names"]}
    print("PROBE " + json.dumps(answer), flush=True)


main()
