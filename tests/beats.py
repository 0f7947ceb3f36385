"""Beat problems as the synthesis loop sets them up (§6), for tests that need a later beat than the first."""

from __future__ import annotations

import dataclasses

import numpy

from workbench.path import merging_path
from workbench.wingbeat import half_width_after


def next_beat(p, beat):
    """The beat after ``beat`` (the one ``p`` chose): blended out of it, restarted at T - tb, judged on a new merging path."""
    committed = p.commit(beat)
    x0, t_s = committed.states[-1].copy(), float(committed.times[-1])
    s_c = float(p.route.closest(x0[:3], s_hint=p.s_start, window=p.window))
    lower = p.lower.copy()
    i = p.names.index("uT")
    lower[i] = max(lower[i], 2.0 * half_width_after(beat))
    return dataclasses.replace(
        p, path=merging_path(p.route, x0[:3], s_c), x0=x0, t_s=t_s, T=float(p.T + beat.duration), prev=beat, prev_start=float(p.T),
        lower=lower, x_start=numpy.clip(beat.to_vector(p.symmetric), lower, p.upper), s_start=s_c,
        forward=numpy.asarray(p.route.tangent(s_c), dtype=float),
    )  # fmt: skip
