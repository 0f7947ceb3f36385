"""The hand-written, vectorized C feather kernel (workbench.feather_kernel) against the CasADi one (§4, §4.4).

The compiled step runs the C kernel; the CasADi kernel (the SX trace of the
same numpy code) stays the reference of the interpreter, the gradients and
these tests. They must agree to 1e-12 relative on every output, on every
vector width the CPU has (2, 4, 8 feathers a vector), also where the air
stands still or blows along a segment's normal (the no-lift branches).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy
import pytest

from workbench import feather_kernel
from workbench.birds import available_birds
from workbench.errors import CompilationError
from workbench.feathers import build_feathers
from workbench.simulate import build
from workbench.skeleton import build_skeleton
from workbench.wingbeat import targets

BIRDS = available_birds()


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("kernel-cache")


def _states(fm, seed):
    """Random states of the bird (joint angles, rates, bends, wind), then two where no segment lifts."""
    rng = numpy.random.default_rng(seed)
    out = []
    for _ in range(4):
        q = numpy.concatenate([rng.normal(0, 1, 3), rng.normal(0, 1, 4), rng.normal(0, 0.4, 14)])
        q[3:7] /= numpy.linalg.norm(q[3:7])
        out.append((q, rng.normal(0, 4, 20), float(rng.uniform(0, 0.8)), rng.normal(0, 0.15, fm.n_states), rng.normal(0, 3, 3)))
    q0 = numpy.zeros(21)
    q0[6] = 1.0
    out.append((q0, numpy.zeros(20), 0.3, numpy.zeros(fm.n_states), numpy.zeros(3)))  # still air: nothing moves
    v = numpy.zeros(20)
    v[2] = -5.0  # falling flat, wings level: the air along every spread feather's normal
    out.append((q0, v, 0.0, numpy.zeros(fm.n_states), numpy.zeros(3)))
    return out


def _rel(a, b):
    a, b = numpy.asarray(a, dtype=float), numpy.asarray(b, dtype=float)
    return float(numpy.abs(a - b).max() / max(1e-300, numpy.abs(b).max())) if b.size and numpy.abs(b).max() > 0 else float(numpy.abs(a).max())


@pytest.mark.parametrize("name", BIRDS)
def test_c_kernel_equals_the_casadi_kernel(name, cache):
    sk = build_skeleton(name)
    fm = build_feathers(sk.bird, sk)
    reference = fm.casadi_function()
    c_function, sources = fm.c_kernel_function(cache)
    assert len(sources) == 2 and all("#pragma GCC target" in src for src, _, _ in sources)
    for state in _states(fm, 3):
        want = reference(*state)
        got = c_function(*state)
        for i, (g, w) in enumerate(zip(got, want)):
            assert _rel(g, w) <= 1e-12, (name, reference.name_out(i))


CHILD = textwrap.dedent(
    """
    import json, sys
    import numpy
    from workbench.feathers import build_feathers
    from workbench.skeleton import build_skeleton
    sys.path.insert(0, sys.argv[2])
    from test_feather_kernel import _states
    sk = build_skeleton("sparrow")
    fm = build_feathers(sk.bird, sk)
    f, _ = fm.c_kernel_function(sys.argv[1])
    print(json.dumps([[numpy.asarray(o).ravel().tolist() for o in f(*s)] for s in _states(fm, 5)]))
    """
)


def test_every_vector_width_gives_the_same_numbers(cache):
    """The 8-, 4- and 2-lane loops (capped by WORKBENCH_KERNEL_LANES) all agree with the CasADi kernel."""
    sk = build_skeleton("sparrow")
    fm = build_feathers(sk.bird, sk)
    want = [[numpy.asarray(o).ravel() for o in fm.casadi_function()(*s)] for s in _states(fm, 5)]
    here = os.path.dirname(__file__)
    for lanes in ("8", "4", "2"):
        env = dict(os.environ, WORKBENCH_KERNEL_LANES=lanes)
        done = subprocess.run([sys.executable, "-c", CHILD, str(cache), here], capture_output=True, text=True, env=env, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        got = json.loads(done.stdout)
        for g_state, w_state in zip(got, want):
            for g, w in zip(g_state, w_state):
                assert _rel(g, w) <= 1e-12, lanes


def test_compiled_simulator_runs_the_c_kernel_and_keeps_to_the_casadi_one_over_a_beat(cache):
    c_sim = build("eagle", mode="compiled", cache_dir=cache)
    casadi_sim = build("eagle", mode="compiled", cache_dir=cache, feather_kernel="casadi")
    assert c_sim.feather_kernel == "c" and casadi_sim.feather_kernel == "casadi"
    beat = c_sim.bird.default_wingbeat()
    x0 = c_sim.initial_state(angles=targets(beat, 0.0, c_sim.bird.limits).q)
    a, b = c_sim.simulate(beat, x0), casadi_sim.simulate(beat, x0)
    assert _rel(a.states, b.states) <= 1e-12
    assert _rel(a.aero_force, b.aero_force) <= 1e-12
    assert _rel(a.feather_backward_sq, b.feather_backward_sq) <= 1e-12


def test_without_the_c_kernel_the_step_keeps_the_casadi_kernel(cache, monkeypatch):
    def fails(*args, **kwargs):
        raise CompilationError("no vector math here")

    monkeypatch.setattr(feather_kernel, "kernel_function", fails)
    sk = build_skeleton("raven")  # a fresh model: no C kernel cached on it
    sim = build(sk, mode="compiled", cache_dir=cache)
    assert sim.mode == "compiled" and sim.feather_kernel == "casadi"
    with pytest.raises(CompilationError, match="no vector math"):
        build(sk, mode="compiled", cache_dir=cache, feather_kernel="c")


def test_interpreted_and_numpy_modes_never_build_it(cache, monkeypatch):
    def must_not_run(*args, **kwargs):
        raise AssertionError("the C kernel was built for a mode that does not compile")

    monkeypatch.setattr(feather_kernel, "kernel_function", must_not_run)
    sk = build_skeleton("raven")
    assert build(sk, mode="interpreted").feather_kernel == "casadi"
    assert build(sk, mode="numpy").feather_kernel == "casadi"


def test_bad_feather_kernel_option_is_a_clear_error():
    from workbench.errors import ParameterError

    with pytest.raises(ParameterError, match="feather_kernel"):
        build("eagle", mode="numpy", feather_kernel="fortran")


def test_kernel_source_refuses_a_plan_that_does_not_fit():
    sk = build_skeleton("sparrow")
    fm = build_feathers(sk.bird, sk)
    twist, gs, n = fm._kinds()[0]
    plan = fm._kernel_plan(twist, gs, {g.body: 0 for g in fm.groups})
    bad = feather_kernel.KernelPlan(**{**plan.__dict__, "consts": plan.consts[:, :-1]})
    with pytest.raises(ValueError, match="constants of shape"):
        feather_kernel.kernel_source("wbk_bad", bad, sk.bird.lift, sk.bird.drag, fm.rho)


def test_a_checkpoint_resumes_only_on_the_kernel_it_was_written_with(cache, tmp_path):
    from workbench import synthesis

    traced = build("eagle", mode="compiled", cache_dir=cache, feather_kernel="casadi")
    synthesis.synthesize("eagle", "eagle-cruise", iterations=2, seed=1, max_beats=1, out=tmp_path, simulator=traced)
    with pytest.raises(synthesis.CheckpointError, match="simulator"):
        synthesis.synthesize("eagle", "eagle-cruise", iterations=2, seed=1, max_beats=1, out=tmp_path, resume=True, simulator=build("eagle", mode="compiled", cache_dir=cache))
    again = synthesis.synthesize("eagle", "eagle-cruise", iterations=2, seed=1, max_beats=1, out=tmp_path, resume=True, simulator=traced)
    assert again.beats


def test_the_c_kernel_is_built_once_per_cache_folder(tmp_path):
    """One kernel per cache folder, reused: a second folder gets (and holds) its own compiled library."""
    fm = build_feathers("sparrow", build_skeleton("sparrow"))
    first, second = tmp_path / "a", tmp_path / "b"
    kernel_a = fm.c_kernel_function(first)
    assert fm.c_kernel_function(first) is kernel_a  # cached
    assert not second.exists() or not any(second.iterdir())
    kernel_b = fm.c_kernel_function(second)
    assert kernel_b is not kernel_a
    assert any(second.rglob("*.so")), "the second folder holds its own compiled kernel"
