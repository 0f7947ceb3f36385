"""Figures and widget apps for the skeleton (§4, Figure 2) and the flight feathers (§4, §4.4, Figures 3 and 7).

Static figures (return a :class:`matplotlib.figure.Figure`):

* :func:`plot_skeleton` -- Figure 2: the 11 links, the 14 joints and their
  axes, the trunk and the feather outlines of a bird in one pose, in 3D, as a
  three-view (top, front, side), or both, with a gauge of every DOF against
  its joint limits.
* :func:`plot_feather_bending` -- one feather held in a stream, side view:
  the steady bend of its vane segments on a downstroke (air from below) and
  an upstroke (air from above), §4.
* :func:`plot_primary_twist` -- Figure 3: the primaries' twist about their
  shafts on both strokes, and a cut across the hand wing showing the slots it
  opens between neighbouring primaries.
* :func:`plot_overlap_areas` -- Figure 7: the polygons joining the roots and
  tips of adjacent feathers, their areas ``a_p``, ``a_s`` and the overlap
  scales ``s`` of §4.4.

Widget apps (a :class:`workbench.viz.apps.WidgetAppBox`, an ``ipywidgets.VBox``):
:func:`explore_skeleton` (every DOF on a slider whose ends are the bird's
joint limits) and :func:`explore_feathers` (air speed, stream angle and wing
spread).

Nothing here is physics: poses come from :mod:`workbench.skeleton`, feather
geometry, bending and twist from :class:`workbench.feathers.FeatherModel`.
The steady state of the feather law is found from the model's own rates
(:meth:`FeatherModel.wrenches`, traced once per bird with CasADi for its
exact Jacobian): see :func:`feather_steady_state`.

This module gathers the names of six modules, one concern each:

* :mod:`workbench.viz.bird_pose` -- the bird's models (:func:`bird_models`)
  and its poses (:func:`skeleton_pose`), as numbers;
* :mod:`workbench.viz.feather_states` -- the feathers' steady states in a
  stream, the cut across the hand wing, the overlap scales, as numbers;
* :mod:`workbench.viz.skeleton_figure` -- Figure 2;
* :mod:`workbench.viz.feather_figures` -- the bending figure, Figures 3 and 7;
* :mod:`workbench.viz.bird_apps` -- the two apps;
* :mod:`workbench.viz.bird_style` -- the colours and labels they share.

As in the other viz modules, each figure is drawn by a "panel" that creates
its artists once and then moves their data; the apps re-render one figure to
PNG on every change. Angles are given in radians to the functions and shown
in degrees on sliders and labels.
"""

from __future__ import annotations

from workbench.viz.bird_apps import APP_DPI, explore_feathers, explore_skeleton
from workbench.viz.bird_pose import (
    TRUNK_ROTATIONS,
    BirdModels,
    BirdPose,
    bird_models,
    pose_angles,
    rest_angles,
    skeleton_pose,
    trunk_quaternion,
)
from workbench.viz.bird_style import (
    AXIS_COLORS,
    BONE_COLORS,
    DOWNSTROKE_COLOR,
    REST_COLOR,
    ROW_COLORS,
    ROW_EDGES,
    TRUNK_COLOR,
    UPSTROKE_COLOR,
)
from workbench.viz.feather_figures import (
    BendingPanel,
    OverlapPanel,
    ScaleCurvePanel,
    SectionPanel,
    TwistBarsPanel,
    plot_feather_bending,
    plot_overlap_areas,
    plot_primary_twist,
)
from workbench.viz.feather_states import (
    FeatherScene,
    FeatherStream,
    SectionPlane,
    SteadyFeathers,
    feather_choices,
    feather_scene,
    feather_steady_state,
    feather_stream,
    overlap_scale_curve,
    primary_sections,
    section_plane,
    stream_pose,
    stream_velocity,
)
from workbench.viz.skeleton_figure import LimitsPanel, Skeleton3DPanel, ThreeViewPanel, plot_skeleton

__all__ = [
    "APP_DPI",
    "AXIS_COLORS",
    "BONE_COLORS",
    "DOWNSTROKE_COLOR",
    "REST_COLOR",
    "ROW_COLORS",
    "ROW_EDGES",
    "TRUNK_COLOR",
    "TRUNK_ROTATIONS",
    "UPSTROKE_COLOR",
    "BendingPanel",
    "BirdModels",
    "BirdPose",
    "FeatherScene",
    "FeatherStream",
    "LimitsPanel",
    "OverlapPanel",
    "ScaleCurvePanel",
    "SectionPanel",
    "SectionPlane",
    "Skeleton3DPanel",
    "SteadyFeathers",
    "ThreeViewPanel",
    "TwistBarsPanel",
    "bird_models",
    "explore_feathers",
    "explore_skeleton",
    "feather_choices",
    "feather_scene",
    "feather_steady_state",
    "feather_stream",
    "overlap_scale_curve",
    "plot_feather_bending",
    "plot_overlap_areas",
    "plot_primary_twist",
    "plot_skeleton",
    "pose_angles",
    "primary_sections",
    "rest_angles",
    "section_plane",
    "skeleton_pose",
    "stream_pose",
    "stream_velocity",
    "trunk_quaternion",
]
