"""The bird's left/right mirror symmetry (§4: one set of joint limits, masses and feathers for both sides).

A symmetric beat from a symmetric state stays symmetric, in exact arithmetic:
the right wing mirrors the left, the trunk neither rolls, yaws nor slides
sideways. In floating point the two sides' sums round differently, and a
bird's lateral motion is unstable (measured: a raven's sideways offset, from
1e-16 m, grew e-fold every 0.3 s in cruise, and into a 10 deg bank over the
6 s of raven-perch),
so symmetric flight needs its state projected back onto the symmetric
states now and then (:meth:`MirrorCoordinates.symmetrize`). The periodic
trim beat (:mod:`workbench.optimize.periodic`) works in the symmetric half
``z`` of the state only; the synthesis (§6) projects its planar flights
after every beat.

Symmetric flight here is in the world's x-z plane: the trunk's orientation
is a pitch about y, its lateral entries (sideways position and motion, roll,
yaw, the tail's twist) are zero.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import casadi as _ca
import numpy as _numpy

from workbench.errors import ParameterError
from workbench.skeleton import TREE_DOFS

if TYPE_CHECKING:
    from workbench.simulate import Simulator

__all__ = ["MirrorCoordinates"]


class MirrorCoordinates:
    """The symmetric half ``z`` of a simulator's state ``x``, for a symmetric beat.

    ``z = [pitch, v_x, v_z, ω_y, left-wing and tail-bend angles, their rates,
    tail spread, left feather states]``: pitch in rad (nose up positive),
    velocities in the trunk frame. :meth:`expand` builds the full state (the
    right side mirrored, the lateral entries zero), :meth:`reduce` reads
    ``z`` back; both work on numpy and CasADi columns.
    """

    def __init__(self, simulator: Simulator):
        layout, names = simulator.layout, simulator.names
        self.n_x = layout.size
        self.position = layout.POSITION
        quat = list(range(layout.QUATERNION.start, layout.QUATERNION.stop))
        self.qy, self.qw = quat[1], quat[3]  # (x, y, z, w)
        lin, ang = layout.LINEAR_VELOCITY.start, layout.ANGULAR_VELOCITY.start
        joints = [d for d in TREE_DOFS if d.endswith("_left")] + ["tail_bend"]
        entries = [lin, lin + 2, ang + 1]
        entries += [layout.joint_angle(d) for d in joints] + [layout.joint_rate(d) for d in joints] + [layout.TAIL_SPREAD]
        entries += [i for i in range(layout.FEATHERS.start, layout.FEATHERS.stop) if "_left." in names[i]]
        self.entries = tuple(entries)
        self.names = ("pitch",) + tuple(names[i] for i in entries)
        self.n = len(self.names)
        expand = _numpy.zeros((self.n_x, self.n - 1))
        for j, i in enumerate(entries):
            expand[i, j] = 1.0
            if "_left" in names[i]:
                partner = names[i].replace("_left", "_right")
                if partner not in names:
                    raise ParameterError("simulator.names", names[i], f"a left entry with a mirror partner {partner!r}")
                expand[names.index(partner), j] = 1.0
        covered = expand.any(axis=1)
        covered[[self.qy, self.qw]] = True
        covered[[self.position.start, self.position.start + 2]] = True  # x and z: carried as the displacement
        #: Entries that are zero in symmetric flight: the sideways position and motion, roll and yaw, the tail's twist.
        self.lateral = tuple(int(i) for i in _numpy.flatnonzero(~covered))
        self._expand = expand
        self._reduce = _numpy.zeros((self.n - 1, self.n_x))
        self._reduce[_numpy.arange(self.n - 1), list(entries)] = 1.0

    def expand(self, z, position=(0.0, 0.0, 0.0)):
        """The full state (n_x,) of a symmetric half ``z`` (n,), at ``position`` (world, m)."""
        if isinstance(z, (_ca.MX, _ca.SX)):
            x = _ca.mtimes(_ca.sparsify(_ca.DM(self._expand)), z[1:])
            unit = lambda i: _ca.sparsify(_ca.DM(_numpy.eye(self.n_x)[:, i]))
            x += unit(self.qy) * _ca.sin(-z[0] / 2) + unit(self.qw) * _ca.cos(z[0] / 2)
            for k, i in enumerate(range(self.position.start, self.position.stop)):
                if not (isinstance(position[k], (int, float)) and position[k] == 0.0):
                    x += unit(i) * position[k]
            return x
        z = _numpy.asarray(z, dtype=float).reshape(-1)
        x = self._expand @ z[1:]
        x[self.qy], x[self.qw] = math.sin(-z[0] / 2), math.cos(z[0] / 2)
        x[self.position] = _numpy.asarray(position, dtype=float)
        return x

    def reduce(self, x):
        """The symmetric half ``z`` (n,) of a full state ``x`` (its left side; the lateral entries are dropped)."""
        if isinstance(x, (_ca.MX, _ca.SX)):
            return _ca.vertcat(-2 * _ca.atan2(x[self.qy], x[self.qw]), x[list(self.entries)])
        x = _numpy.asarray(x, dtype=float).reshape(-1)
        return _numpy.concatenate([[-2 * math.atan2(x[self.qy], x[self.qw])], self._reduce @ x])

    def asymmetry(self, x) -> float:
        """How far a state (n_x,) is from symmetric flight: the largest lateral entry or left-right difference."""
        x = _numpy.asarray(x, dtype=float).reshape(-1)
        p = x[self.position]
        return float(_numpy.max(_numpy.abs(x - self.expand(self.reduce(x), (p[0], 0.0, p[2])))))

    def symmetrize(self, x, y: float | None = None):
        """The symmetric state nearest ``x`` (n_x,): the left side mirrored onto the right, the lateral entries zero.

        The sideways position becomes ``y`` (default: ``x``'s own); forward
        position, height and pitch are kept.
        """
        x = _numpy.asarray(x, dtype=float).reshape(-1)
        p = x[self.position]
        return self.expand(self.reduce(x), (p[0], p[1] if y is None else float(y), p[2]))
