"""Figures and widgets (matplotlib, ipywidgets, pyvista) above the physics.

One call per figure, as in a lesson cell: ``workbench.viz.plot_composite_functions(0.2, 0.8)``.
The names below are re-exported lazily from the modules listed in ``_EXPORTS``,
so ``import workbench.viz`` stays cheap; physics modules never import this
package. Every ``explore_*`` app is built with :mod:`workbench.viz.apps`,
whose docstring shows how to build one of your own.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "wingbeat": (
        "plot_composite_functions",
        "plot_phase_transform",
        "plot_targets",
        "plot_blend",
        "explore_composite_functions",
        "explore_phase_transform",
        "explore_blending",
    ),
    "aero": ("plot_coefficient_curves", "plot_segment_in_stream", "explore_lift_and_drag"),
    "bird": ("plot_skeleton", "explore_skeleton", "plot_feather_bending", "plot_primary_twist", "plot_overlap_areas", "explore_feathers"),
    "scene": ("bird_meshes", "bird_scene", "render_bird", "wingtip_paths", "animate_flight", "interactive", "interactive_backend", "show_animation"),
    "rollout": ("plot_wingtip_paths", "plot_trunk_motion"),
    "flight": ("plot_trunk_path", "plot_joint_tracking", "plot_aero_forces", "plot_bird_pose", "animate_wingbeat", "explore_wingbeat"),
    "synthesis": (
        "plot_flight_path",
        "plot_flight_speed",
        "plot_objective_terms",
        "plot_annealing",
        "plot_flight_summary",
        "beat_problem",
        "objective_integrands",
        "plot_weighted_terms",
        "plot_objective_integrands",
        "plot_duration_sweep",
        "explore_objective",
        "explore_annealing",
        "load_flights",
        "flights_table",
        "explore_flights",
    ),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"workbench.viz.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'workbench.viz' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
