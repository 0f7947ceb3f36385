"""One bird model: a bird file's :class:`~workbench.birds.Bird` with the skeleton and feathers built from it (§4).

A bird file becomes three objects: the :class:`~workbench.birds.Bird` (the
file's numbers), its :class:`~workbench.skeleton.Skeleton` (the articulated
tree of §4, Figure 2) and its :class:`~workbench.feathers.FeatherModel` (the
feathers of §4 and §4.4). :func:`bird_model` builds them once and keeps them:
the lessons' apps, the 3D scene and the simulator all ask for the same bird
many times; :func:`workbench.simulate.simulator` keeps the simulators built
from a model the same way, so a compiled step is loaded once per session.

::

    model = bird_model("eagle")
    model.skeleton, model.feathers, model.layout   # the state layout (workbench.state)
    bird, skeleton, feathers = model
"""

from __future__ import annotations

import dataclasses
import math
import os

from workbench.birds import Bird, load_bird
from workbench.errors import BirdFileError, ParameterError
from workbench.feathers import FeatherModelProtocol, build_feathers
from workbench.skeleton import Skeleton, build_skeleton
from workbench.state import StateLayout, state_names

__all__ = ["BirdModel", "bird_model", "check_consistency", "clear_cache", "spread_pose", "stability_bound", "SPAN_TOLERANCE"]

#: How many birds the cache keeps (a lesson switches between three; users add a few).
CACHE_SIZE = 8


@dataclasses.dataclass(frozen=True, eq=False)
class BirdModel:
    """A bird, its skeleton and its feather model, built once (:func:`bird_model`)."""

    bird: Bird
    skeleton: Skeleton
    feathers: FeatherModelProtocol

    def __iter__(self):
        """``bird, skeleton, feathers = model`` (the triple lessons unpack)."""
        return iter((self.bird, self.skeleton, self.feathers))

    @property
    def name(self) -> str:
        return self.bird.name

    @property
    def layout(self) -> StateLayout:
        """Where each part of this bird's state vector sits (:class:`workbench.state.StateLayout`)."""
        return StateLayout(int(self.feathers.n_states))

    @property
    def n_x(self) -> int:
        """Length of a state vector: q (21), v (20), tail spread (1), feather states."""
        return self.layout.size

    @property
    def state_names(self) -> tuple[str, ...]:
        return state_names(tuple(self.feathers.state_names))


_BY_FILE: dict = {}
_BY_OBJECT: dict = {}


#: Relative tolerance of the modelled span and wing area against the bird file's ``[reference]``.
SPAN_TOLERANCE = 0.10


def spread_pose(skeleton: Skeleton):
    """The pose the span and wing area are measured at: ``(q, tail_spread)``.

    Every joint at the middle of its range, the elbow and wrist at their
    spread limit (the wing fully spread, :func:`workbench.feathers.wing_spread`
    = 1), the tail spread at mid-range; trunk level at the origin.
    """
    from workbench.wingbeat import CONTROLLED_DOFS

    angles = 0.5 * (skeleton.q_lo + skeleton.q_hi)
    for i, dof in enumerate(CONTROLLED_DOFS):
        if dof.startswith(("elbow_bend", "wrist_bend")):
            angles[i] = skeleton.q_hi[i]
    return skeleton.configuration(angles), float(angles[CONTROLLED_DOFS.index("tail_spread")])


def stability_bound(zeta: float) -> float:
    """Largest ``omega dt`` at which semi-implicit Euler keeps an explicit PD joint stable.

    For ``I q'' = -k1 q - k2 q'`` stepped ``v+ = v + dt a(q, v)``, ``q+ = q + dt v+``
    the step's eigenvalues stay inside the unit circle while
    ``(omega dt)^2 + 4 zeta (omega dt) < 4``, i.e. ``omega dt < 2 (sqrt(1 + zeta^2) - zeta)``
    (2 without damping, 1.24 at the bundled birds' zeta = 0.5;
    tests/test_skeleton.py keeps the bundled birds at omega dt <= 0.5).
    """
    return 2.0 * (math.sqrt(1.0 + zeta * zeta) - zeta)


def check_consistency(model: "BirdModel") -> None:
    """Raise :class:`BirdFileError` (naming the bird file and field) if the built bird is physically inconsistent.

    * The span and wing area its skeleton and feathers make at
      :func:`spread_pose` must lie within :data:`SPAN_TOLERANCE` of
      ``reference.span_m`` and ``reference.wing_area_m2``.
    * Every joint's PD mode (:meth:`workbench.skeleton.Skeleton.pd_modes`:
      ``omega = sqrt(k1 / I)``, ``I`` its effective inertia in the neutral
      pose) must satisfy ``omega dt < stability_bound(zeta)`` at the file's
      time step: the paper's explicit PD (section 3, ``stable_pd=False``)
      would otherwise blow up. (The default stable PD stays stable beyond it,
      but then the joint lags its target by more than a time step.)

    :func:`bird_model` runs it on every model it builds. These checks need the
    built skeleton and feathers, so they live here, one layer above
    :mod:`workbench.birds`, whose loader checks what the file's numbers alone
    can tell (the link masses against the body mass): the loader cannot import
    the skeleton without an import cycle, and every consumer of a bird
    (simulator, CLI, lessons, 3D scene) goes through :func:`bird_model`.
    """
    bird, skeleton, feathers = model.bird, model.skeleton, model.feathers
    if bird.feathers is not None:
        q, tail_spread = spread_pose(skeleton)
        geometry = feathers.geometry(q, tail_spread, feathers.initial_state())
        ref = bird.reference
        for field, modelled, stated, what in (
            ("reference.span_m", geometry.span(), ref.span, "span (m)"),
            ("reference.wing_area_m2", geometry.wing_area, ref.wing_area, "wing area (m²)"),
        ):
            if abs(modelled - stated) > SPAN_TOLERANCE * stated:
                raise BirdFileError(
                    bird.path,
                    field,
                    f"within {SPAN_TOLERANCE:.0%} of the {what} the skeleton and feathers make, {modelled:.4g} "
                    f"(measured with the wings spread: joints at mid-range, elbow and wrist at their spread limit); "
                    f"check the [skeleton] link lengths and the [feathers] lengths and fan angles, or this number",
                    stated,
                )
    for mode in skeleton.pd_modes():
        bound = stability_bound(mode.zeta)
        if not mode.omega_dt < bound:
            joint = mode.dof.removesuffix("_left").removesuffix("_right")
            raise BirdFileError(
                bird.path,
                f"skeleton.gains.{joint}.k1_N_m_per_rad",
                f"a gain whose PD mode the time step resolves: omega dt = sqrt(k1 / I) dt = {mode.omega_dt:.3g} "
                f"(I = {mode.inertia:.3g} kg m2 the joint's effective inertia, dt = {bird.time_step:g} s) must stay below "
                f"semi-implicit Euler's stability bound 2 (sqrt(1 + zeta^2) - zeta) = {bound:.3g} at its damping ratio "
                f"zeta = k2 / (2 sqrt(k1 I)) = {mode.zeta:.3g}; lower k1, or the time step",
                mode.k1,
            )


def bird_model(bird="eagle") -> BirdModel:
    """The :class:`BirdModel` of a bird, built once and cached.

    Parameters
    ----------
    bird : str, os.PathLike, Bird or BirdModel
        A bundled bird's name, a bird file's path (read again when the file
        changes, so an edited file is seen), or a :class:`~workbench.birds.Bird`
        (cached by identity: it is immutable).

    Raises
    ------
    BirdFileError
        For an unknown name or a bad file (:func:`workbench.birds.load_bird`),
        or a physically inconsistent bird (:func:`check_consistency`).
    """
    if isinstance(bird, BirdModel):
        return bird
    if isinstance(bird, Bird):
        key, cache = id(bird), _BY_OBJECT
    elif isinstance(bird, (str, os.PathLike)):
        path = os.fspath(bird)
        key, cache = (path, os.stat(path).st_mtime_ns if os.path.isfile(path) else None), _BY_FILE
    else:
        raise ParameterError("bird", bird, "a bundled bird name, a bird file path, a workbench.birds.Bird or a BirdModel")
    if key not in cache:
        b = bird if isinstance(bird, Bird) else load_bird(bird)
        skeleton = build_skeleton(b)
        model = BirdModel(b, skeleton, build_feathers(b, skeleton))
        check_consistency(model)
        if len(cache) >= CACHE_SIZE:
            cache.pop(next(iter(cache)))
        # A Bird keyed by id() is held by its model, so its id is not reused while cached.
        cache[key] = model
    return cache[key]


def clear_cache() -> None:
    """Forget every cached model (a simulator built from one keeps it)."""
    _BY_FILE.clear()
    _BY_OBJECT.clear()
