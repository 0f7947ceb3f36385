"""A bird's models and its poses, as the numbers the skeleton and feather figures draw (§4, Figure 2).

* :func:`bird_models` -- the bird, its skeleton and its feather model
  (:class:`workbench.model.BirdModel`), built once per bird.
* :func:`rest_angles`, :func:`pose_angles` -- the 15 controlled angles of a
  pose, checked against the bird's joint limits; :func:`trunk_quaternion`
  the trunk's orientation from roll, pitch and yaw.
* :func:`skeleton_pose` -- everything drawn of one pose (:class:`BirdPose`):
  bones, joints and their axes, a schematic trunk, the unloaded feathers.

Nothing here draws: poses come from :mod:`workbench.skeleton`, feather
geometry from :class:`workbench.feathers.FeatherModel`.
"""

from __future__ import annotations

import math
from typing import Mapping, NamedTuple

import numpy

from workbench.errors import ParameterError
from workbench.model import BirdModel, bird_model
from workbench.wingbeat import CONTROLLED_DOFS

#: The trunk's rotations (the skeleton's DOF names), shown on sliders as roll, pitch, yaw.
TRUNK_ROTATIONS = ("trunk_roll", "trunk_pitch", "trunk_yaw")


# --- the models of a bird, built once -----------------------------------------------------


#: The bird, its skeleton and its feather model, built once (the one cache of :mod:`workbench.model`).
BirdModels = BirdModel


def bird_models(bird="eagle") -> BirdModel:
    """The :class:`workbench.model.BirdModel` of a bird (a bundled name, a file path or a Bird), cached.

    :func:`workbench.model.bird_model`: the apps ask for it on every bird
    change; a file is read again when it changes (a student editing a bird
    file sees the edit). It unpacks as ``bird, skeleton, feathers``.
    """
    return bird_model(bird)


# --- poses ------------------------------------------------------------------------------


def rest_angles(bird="eagle") -> numpy.ndarray:
    """The pose drawn when none is given: the 15 controlled angles (rad), ordered as CONTROLLED_DOFS.

    Every DOF at the value nearest zero that its joint limits allow (zero is
    the skeleton's reference: wings straight out, tail straight back, §4), so
    the wings are fully spread (elbow and wrist bend at their upper limits);
    the tail spread half way through its range.
    """
    sk = bird_models(bird).skeleton
    angles = numpy.clip(0.0, sk.q_lo, sk.q_hi)
    i = CONTROLLED_DOFS.index("tail_spread")
    angles[i] = 0.5 * (sk.q_lo[i] + sk.q_hi[i])
    return angles


def pose_angles(bird, angles=None, check_limits=True) -> numpy.ndarray:
    """The 15 controlled angles (rad) of a pose given as ``None``, a partial mapping or a full array.

    Parameters
    ----------
    bird : str, Bird or BirdModels
    angles : None, mapping or array (15,)
        ``None``: :func:`rest_angles`. A mapping ``{dof: angle}`` (names of
        :data:`workbench.wingbeat.CONTROLLED_DOFS`, rad) changes those DOFs
        of the rest pose. An array gives all 15 in CONTROLLED_DOFS order.
    check_limits : bool
        Refuse angles outside the bird's joint limits ``[q_lo, q_hi]`` (§4.1).

    Raises
    ------
    ParameterError
        An unknown DOF name, a wrong length, a non-finite angle, or (with
        ``check_limits``) an angle outside its limits.
    """
    sk = bird_models(bird).skeleton
    if angles is None:
        out = rest_angles(bird)
    elif isinstance(angles, Mapping):
        out = rest_angles(bird)
        for dof, value in angles.items():
            if dof not in CONTROLLED_DOFS:
                raise ParameterError("angles", dof, f"DOF names from {CONTROLLED_DOFS}")
            out[CONTROLLED_DOFS.index(dof)] = finite_number(value, f"angles[{dof!r}]")
    else:
        out = numpy.array(angles, dtype=float).reshape(-1)
        if out.size != len(CONTROLLED_DOFS):
            raise ParameterError("angles.shape", numpy.shape(angles), f"({len(CONTROLLED_DOFS)},) ordered as CONTROLLED_DOFS")
        if not numpy.all(numpy.isfinite(out)):
            raise ParameterError("angles", angles, "finite angles in radians")
    if check_limits:
        for i, dof in enumerate(CONTROLLED_DOFS):
            lo, hi = sk.q_lo[i], sk.q_hi[i]
            if not lo - 1e-9 <= out[i] <= hi + 1e-9:
                raise ParameterError(
                    f"angles[{dof!r}]", out[i],
                    f"an angle within the joint limits [{math.degrees(lo):.1f}°, {math.degrees(hi):.1f}°] "
                    f"= [{lo:.4f}, {hi:.4f}] rad (§4.1)",
                )
    return out


def finite_number(value, name) -> float:
    """``value`` as a finite float; a :class:`~workbench.errors.ParameterError` naming ``name`` otherwise."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "a number") from None
    if not math.isfinite(x):
        raise ParameterError(name, value, "a finite number")
    return x


def trunk_quaternion(roll=0.0, pitch=0.0, yaw=0.0) -> numpy.ndarray:
    """The trunk's orientation ``(x, y, z, w)`` for roll, pitch, yaw (rad): ``R = R_z(yaw) R_y(pitch) R_x(roll)``.

    Roll about the trunk's forward axis x, pitch about its left axis y
    (positive pitches the nose down, as ``trunk_pitch`` of
    :data:`workbench.skeleton.TRUNK_DOFS`), yaw about the up axis z
    (positive turns left).
    """
    from workbench.spatial import rotation_about_axis, rotation_to_quat

    roll, pitch, yaw = (finite_number(a, n) for a, n in ((roll, "roll"), (pitch, "pitch"), (yaw, "yaw")))
    R = rotation_about_axis((0, 0, 1), yaw) @ rotation_about_axis((0, 1, 0), pitch) @ rotation_about_axis((1, 0, 0), roll)
    return rotation_to_quat(R)


class BirdPose(NamedTuple):
    """Everything drawn of one pose, world frame (m), numpy.

    Attributes
    ----------
    angles : (15,)
        The controlled angles (rad), CONTROLLED_DOFS order.
    q : (21,)
        The tree's configuration.
    bones : (11, 2, 3)
        Each link of :data:`workbench.skeleton.LINKS` from its joint to its tip.
    joints : (14, 3)
        Joint positions, tree order (= CONTROLLED_DOFS without tail spread).
    joint_axes : (14, 3)
        The joints' unit axes.
    joint_dofs : tuple of 14 str
        Each joint's DOF name.
    trunk : (M, 4, 3)
        Quads of a schematic trunk and head (an ellipsoid of the trunk's
        length, as the bird files size its inertia).
    feathers : workbench.feathers.FeatherGeometry
        The feathers, unloaded (all bend and twist angles zero).
    """

    angles: numpy.ndarray
    q: numpy.ndarray
    bones: numpy.ndarray
    joints: numpy.ndarray
    joint_axes: numpy.ndarray
    joint_dofs: tuple
    trunk: numpy.ndarray
    feathers: object


def _ellipsoid_quads(center, semi_axes, n_around=12, n_along=7):
    """Quads (n, 4, 3) of an ellipsoid whose long axis is x, in the trunk frame."""
    u = numpy.linspace(0.0, math.pi, n_along + 1)  # along x
    v = numpy.linspace(0.0, 2 * math.pi, n_around + 1)
    U, V = numpy.meshgrid(u, v, indexing="ij")
    pts = numpy.stack([-numpy.cos(U) * semi_axes[0], numpy.sin(U) * numpy.cos(V) * semi_axes[1], numpy.sin(U) * numpy.sin(V) * semi_axes[2]], axis=-1)
    pts = pts + numpy.asarray(center)
    quads = numpy.stack([pts[:-1, :-1], pts[1:, :-1], pts[1:, 1:], pts[:-1, 1:]], axis=2)
    return quads.reshape(-1, 4, 3)


def _trunk_shape(length):
    """Schematic trunk (ellipsoid, semi-axes L/2, L/4, L/4), head and beak, in the trunk frame."""
    body = _ellipsoid_quads((0.0, 0.0, 0.0), (0.5 * length, 0.25 * length, 0.25 * length))
    r = 0.14 * length
    head_c = numpy.array([0.5 * length + 0.6 * r, 0.0, 0.12 * length])
    head = _ellipsoid_quads(head_c, (r, 0.9 * r, 0.9 * r), n_around=8, n_along=5)
    tip = head_c + numpy.array([2.2 * r, 0.0, -0.3 * r])
    base = [head_c + numpy.array([0.8 * r, 0.0, 0.35 * r]), head_c + numpy.array([0.8 * r, 0.35 * r, -0.2 * r]),
            head_c + numpy.array([0.8 * r, -0.35 * r, -0.2 * r])]
    beak = numpy.array([[base[i], base[(i + 1) % 3], tip, tip] for i in range(3)])
    return numpy.concatenate([body, head, beak])


def skeleton_pose(bird="eagle", angles=None, trunk=(0.0, 0.0, 0.0), check_limits=True) -> BirdPose:
    """The :class:`BirdPose` of a bird at controlled ``angles`` and trunk ``(roll, pitch, yaw)`` (rad).

    The trunk's centre of mass sits at the world origin. See
    :func:`pose_angles` for the forms ``angles`` may take.
    """
    from workbench.dynamics import forward_kinematics
    from workbench.skeleton import LINKS

    models = bird_models(bird)
    sk, fm = models.skeleton, models.feathers
    a = pose_angles(models, angles, check_limits)
    if len(trunk) != 3:
        raise ParameterError("trunk", trunk, "(roll, pitch, yaw) in radians")
    quat = trunk_quaternion(*trunk)
    q = numpy.asarray(sk.configuration(a, quaternion=quat), dtype=float)
    poses = sk.link_poses(q)
    bones = numpy.array([[poses[n].origin, poses[n].tip] for n in LINKS])
    bones[0, 0] = 2 * poses["trunk"].origin - poses["trunk"].tip  # the trunk: tail end to front end
    R, p = forward_kinematics(sk.tree, q)
    dofs, positions, axes = [], [], []
    for i, dof in enumerate(CONTROLLED_DOFS):
        j = sk.tree_joint[i]
        if j < 0:
            continue
        body = j + 1
        dofs.append(dof)
        positions.append(numpy.asarray(p[body], dtype=float))
        axes.append(numpy.asarray(R[body], dtype=float) @ numpy.asarray(sk.tree.bodies[body].axis, dtype=float))
    Rt = numpy.asarray(poses["trunk"].rotation, dtype=float)
    trunk_quads = _trunk_shape(sk.lengths["trunk"]) @ Rt.T + numpy.asarray(poses["trunk"].origin)
    tail_spread = a[CONTROLLED_DOFS.index("tail_spread")]
    geometry = fm.geometry(q, tail_spread, fm.initial_state())
    return BirdPose(a, q, bones, numpy.array(positions), numpy.array(axes), tuple(dofs), trunk_quads, geometry)


def bird_reach(models) -> float:
    """Radius around the trunk's centre that holds the bird in every pose, m."""
    sk, params = models.skeleton, models.bird.feathers
    bones = sum(sk.lengths[f"{link}_left"] for link in ("upper_arm", "forearm_1", "forearm_2", "hand"))
    wing = float(numpy.linalg.norm(sk.bird.skeleton.trunk.shoulder)) + bones
    wing += max(params.row("primaries").lengths)
    tail = float(numpy.linalg.norm(sk.bird.skeleton.trunk.tail_root)) + sk.lengths["tail_1"] + sk.lengths["tail_2"]
    return 1.05 * max(wing, tail, 0.7 * sk.lengths["trunk"])
