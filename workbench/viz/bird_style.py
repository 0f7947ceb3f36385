"""Colours and labels shared by the skeleton and feather figures of :mod:`workbench.viz.bird`.

Bones are coloured by segment of the limb, feathers by row, joint axes by
joint kind; the downstroke and upstroke have one colour each in every
figure. Nothing here draws.
"""

from __future__ import annotations

# Colours: bones by segment of the limb, feathers by row.
BONE_COLORS = {"trunk": "0.25", "upper_arm": "#8c2d04", "forearm_1": "#d94801", "forearm_2": "#fd8d3c", "hand": "#6a51a3",
               "tail_1": "#238b45", "tail_2": "#41ab5d"}
ROW_COLORS = {"primaries": "#9ecae1", "secondaries": "#c7e9c0", "rectrices": "#fdd0a2"}
ROW_EDGES = {"primaries": "#3182bd", "secondaries": "#31a354", "rectrices": "#e6550d"}
#: One colour per joint kind (side-less), for the joint axes.
AXIS_COLORS = {
    "shoulder_dihedral": "#e41a1c",
    "shoulder_sweep": "#377eb8",
    "shoulder_twist": "#4daf4a",
    "elbow_bend": "#984ea3",
    "forearm_twist": "#ff7f00",
    "wrist_bend": "#a65628",
    "tail_bend": "#f781bf",
    "tail_twist": "#17becf",
}
DOWNSTROKE_COLOR = "tab:blue"
UPSTROKE_COLOR = "tab:orange"
REST_COLOR = "0.55"
TRUNK_COLOR = "#bdb6a8"


def compact_dof_label(dof: str) -> str:
    """A short readable name: ``"shoulder_dihedral_left"`` -> ``"shoulder dihedral (L)"``."""
    for side in ("left", "right"):
        if dof.endswith("_" + side):
            return f"{dof.removesuffix('_' + side).replace('_', ' ')} ({side[0].upper()})"
    return dof.replace("_", " ")


def joint_kind(dof: str) -> str:
    """A DOF's joint without its side: ``"elbow_bend_left"`` -> ``"elbow_bend"`` (the key of :data:`AXIS_COLORS`)."""
    return dof.removesuffix("_left").removesuffix("_right")


def bone_kind(link: str) -> str:
    """A link without its side: ``"hand_left"`` -> ``"hand"`` (the key of :data:`BONE_COLORS`)."""
    return link.removesuffix("_left").removesuffix("_right")


def bone_colors() -> list:
    """The colour of every link of :data:`workbench.skeleton.LINKS` but the trunk, in that order."""
    from workbench.skeleton import LINKS

    return [BONE_COLORS[bone_kind(n)] for n in LINKS[1:]]
