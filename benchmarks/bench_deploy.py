"""Benchmark: the robot evaluator's speed.

- HLP's init time (plan + IK of its keypoints) must stay flat as Generalisation II goes from 5
  to 9 objects: prints the median per count and the 9/5 ratio (target: about 1).
- The physics throughput the optimiser stands on (rollout steps per second, 2 threads),
  against the ~13,000 steps/s measured for this robot in docs/robot.md.
- The sweep on Ray: the same optimisation runs with 1 and with 2 workers (one rollout thread
  each), runs per minute and their ratio (target: close to 2 on 2 cores).
- The A/B of the settings that make runs cheaper, per method, and the budget's plateau are
  `scripts/robot_pilot.py`'s (pilot scenes, never the sweep's).

Needs trained models (models/, from `dvc repro` or `hlp train`).

    python benchmarks/bench_deploy.py [--models models] [--mode corrected] [--scenes 50]
        [--runs 8]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from pipeline import parallel
from pipeline.core.modes import quirks
from pipeline.deploy import cache, init, sto
from pipeline.deploy.scenes import make_scene
from pipeline.deploy.tasks import Shared, Task, run_task
from pipeline.models import TrainedModels
from pipeline.params import OptimiserParams

NOTES_STEPS_PER_S = 13_400  # docs/robot.md: Jaco + 7 boxes, mujoco.rollout, 2 threads


def init_times(models, q, scenes: int) -> None:
    medians = {}
    for n in (5, 7, 9):
        times = []
        for i in range(scenes):
            problem, _ = init.start_problem(make_scene(f"generalisation_2_{n}", 7, i))
            # Best of 3 per scene: the plan is deterministic, the repeats only take out noise.
            times.append(min(init.hlp(problem, models, q).seconds for _ in range(3)))
        medians[n] = float(np.median(times))
        print(
            f"HLP init, {n} objects: median {1000 * medians[n]:.1f} ms over {scenes} "
            "scenes (best of 3 each)"
        )
    print(f"init ratio 9/5 objects: {medians[9] / medians[5]:.2f} (target: flat, about 1)")


def rollout_rate() -> None:
    problem, _ = init.start_problem(make_scene("generalisation_2_9", 7, 0))
    line = init.straight_line(problem)
    roll = sto.Roller(problem, 2, sto.cost.Weights())
    points = np.repeat(line.points[None], 32, axis=0)
    roll(points, line.steps)  # warm up
    t0 = time.perf_counter()
    repeats = 3
    for _ in range(repeats):
        roll(points, line.steps)
    seconds = (time.perf_counter() - t0) / repeats
    steps = len(points) * problem.controls(points[:1], line.steps).shape[1]
    rate = steps / seconds
    print(
        f"rollouts and pricing: {len(points)} x {steps // len(points)} steps (9 objects) in "
        f"{seconds:.2f} s = {rate:,.0f} steps/s; ratio to the notes' {NOTES_STEPS_PER_S:,}: "
        f"{rate / NOTES_STEPS_PER_S:.2f}"
    )


def sweep_rate(runs: int) -> None:
    """The same STO runs (6 iterations of 16 rollouts each) with 1 and 2 tasks at once on one
    local Ray cluster of 2 CPUs, started and warmed up before the clock starts."""
    import ray

    shared = Shared(OptimiserParams(samples=16, iterations=6, patience=100), "corrected", None)
    tasks = [
        Task(make_scene("generalisation_1", 101, i).to_dict(), i, "sto", 0, (101, i), f"b{i}")
        for i in range(runs)
    ]
    rate = {}
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING", log_to_driver=False)
    warm = [Task(t.scene, t.index, "line", 0, t.seed, t.key) for t in tasks[:2]]
    list(
        parallel.run_tasks(
            run_task, [(t,) for t in warm], workers=2, backend="ray", quiet=True,
            shared={"shared": shared},
        )
    )  # fmt: skip
    for workers in (1, 2):
        t0 = time.perf_counter()
        done = list(
            parallel.run_tasks(
                run_task, [(t,) for t in tasks], workers=workers, backend="ray",
                desc=f"{workers} worker(s)", shared={"shared": shared},
            )
        )  # fmt: skip
        seconds = time.perf_counter() - t0
        rate[workers] = 60 * len(done) / seconds
        print(
            f"sweep, {workers} worker(s): {len(done)} runs in {seconds:.1f} s = "
            f"{rate[workers]:.1f} runs/min"
        )
    print(f"sweep throughput ratio 2/1 workers: {rate[2] / rate[1]:.2f} (target: about 2)")
    ray.shutdown()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="models")
    ap.add_argument("--mode", default="corrected")
    ap.add_argument("--scenes", type=int, default=50)
    ap.add_argument("--runs", type=int, default=8)
    args = ap.parse_args()
    models = TrainedModels(Path(args.models) / args.mode / "fold_0")
    init_times(models, quirks(args.mode), args.scenes)
    rollout_rate()
    sweep_rate(args.runs)
    print(f"code fingerprint (hlp) {cache.code_fingerprint('hlp')[:12]}")


if __name__ == "__main__":
    main()
