"""What a whole beat's exact gradient costs against its rollout (issue 11's target: at most 10x).

    python benchmarks/gradient_cost.py                   # the three birds' first cruise beat
    python benchmarks/gradient_cost.py --birds eagle --repeats 20

For each bird: the first beat of ``<bird>-cruise`` as the synthesis sets it
up (:func:`workbench.synthesis.first_beat_problem`), its single-shooting
model (:mod:`workbench.optimize.shooting`: the compiled rollout over the
beat and E of §5.1 on it, reverse-mode AD through both). Printed, best of
``--repeats`` (the machine may be shared): E alone through the model, E and
its gradient through the model, their ratio (the target), and the
simulator's own rollout plus the numpy E (what annealing pays per
candidate). The first call of a model compiles or loads its library:
that is timed apart and not in the ratio.
"""

from __future__ import annotations

import argparse
import time

from workbench.optimize import shooting
from workbench.simulate import simulator
from workbench.synthesis import first_beat_problem

BIRDS = ("eagle", "raven", "sparrow")


def best_time(call, repeats: int) -> float:
    """The shortest of ``repeats`` timed calls, s."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        call()
        times.append(time.perf_counter() - started)
    return min(times)


def measure(bird: str, repeats: int) -> dict:
    sim = simulator(bird)
    problem = first_beat_problem(sim)
    x = problem.x_start
    uT = x[problem.names.index("uT")]
    started = time.perf_counter()
    model = shooting.beat_model(sim, problem.symmetric, shooting.horizon_for(problem))
    evaluator = shooting.BeatEvaluator(model, problem, shooting.steps_for(problem, uT), uT, None)
    evaluator.value(x)
    evaluator.value_and_gradient(x)
    first = time.perf_counter() - started
    value = best_time(lambda: evaluator.value(x), repeats)
    gradient = best_time(lambda: evaluator.value_and_gradient(x), repeats)
    numpy_rollout = best_time(lambda: problem.objective(x), repeats)
    return {
        "bird": bird, "parameters": len(x), "steps": shooting.steps_for(problem, uT), "first_call_s": first,
        "value_s": value, "gradient_s": gradient, "ratio": gradient / value, "simulator_rollout_s": numpy_rollout,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--birds", default=",".join(BIRDS))
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    print(f"{'bird':8} {'params':>6} {'steps':>5} {'E (model)':>10} {'E + grad':>10} {'ratio':>6} {'simulator+E':>12} {'first call':>10}")
    for bird in args.birds.split(","):
        r = measure(bird, args.repeats)
        print(f"{r['bird']:8} {r['parameters']:6d} {r['steps']:5d} {1e3 * r['value_s']:8.1f}ms {1e3 * r['gradient_s']:8.1f}ms "
              f"{r['ratio']:5.1f}x {1e3 * r['simulator_rollout_s']:10.1f}ms {r['first_call_s']:9.1f}s", flush=True)


if __name__ == "__main__":
    main()
