"""Benchmark: the robot evaluator's speed targets (issue 5).

- HLP's init time (plan + IK of its keypoints) must stay flat as Generalisation II goes from 5
  to 9 objects: prints the median per count and the 9/5 ratio (target: about 1).
- HLP's total time is compared with STO's in reports/robot.json (`hlp deploy`); this script
  also prints the physics throughput the optimiser stands on (rollout steps per second, 2
  threads), against the ~13,000 steps/s measured for this robot in sto-notes.md.

Needs trained models (models/, from `dvc repro` or `hlp train`).

    python benchmarks/bench_deploy.py [--models models] [--mode corrected] [--scenes 50]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from mujoco import rollout

from pipeline.core.modes import quirks
from pipeline.deploy import init, sto
from pipeline.deploy.run import make_scene
from pipeline.train.adapter import TrainedModels

NOTES_STEPS_PER_S = 13_400  # sto-notes.md: Jaco + 7 boxes, mujoco.rollout, 2 threads


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="models")
    ap.add_argument("--mode", default="corrected")
    ap.add_argument("--scenes", type=int, default=50)
    args = ap.parse_args()
    models = TrainedModels(Path(args.models) / args.mode / "fold_0")
    q = quirks(args.mode)
    medians = {}
    for n in (5, 7, 9):
        times = []
        for i in range(args.scenes):
            problem, _ = init.start_problem(make_scene(f"generalisation_2_{n}", 7, i))
            # Best of 3 per scene: the plan is deterministic, the repeats only take out noise.
            times.append(min(init.hlp(problem, models, q).seconds for _ in range(3)))
        medians[n] = float(np.median(times))
        print(
            f"HLP init, {n} objects: median {1000 * medians[n]:.1f} ms over {args.scenes} "
            "scenes (best of 3 each)"
        )
    print(f"init ratio 9/5 objects: {medians[9] / medians[5]:.2f} (target: flat, about 1)")

    problem, _ = init.start_problem(make_scene("generalisation_2_9", 7, 0))
    line = init.straight_line(problem)
    params = sto.StoParams(samples=32)
    runner = rollout.Rollout(nthread=params.threads)
    points = np.repeat(line.points[None], params.samples, axis=0)
    sto.rollout_costs(problem, points, line.steps, params, runner)  # warm up
    t0 = time.perf_counter()
    repeats = 3
    for _ in range(repeats):
        sto.rollout_costs(problem, points, line.steps, params, runner)
    seconds = (time.perf_counter() - t0) / repeats
    steps = params.samples * problem.controls(points[:1], line.steps).shape[1]
    rate = steps / seconds
    print(
        f"rollouts: {params.samples} x {steps // params.samples} steps (9 objects) in "
        f"{seconds:.2f} s = {rate:,.0f} steps/s; ratio to the notes' {NOTES_STEPS_PER_S:,}: "
        f"{rate / NOTES_STEPS_PER_S:.2f}"
    )


if __name__ == "__main__":
    main()
