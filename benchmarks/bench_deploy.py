"""Benchmark: the robot evaluator's speed targets.

- HLP's init time (plan + IK of its keypoints) must stay flat as Generalisation II goes from 5
  to 9 objects: prints the median per count and the 9/5 ratio (target: about 1).
- The physics throughput the optimiser stands on (rollout steps per second, 2 threads),
  against the ~13,000 steps/s measured for this robot in sto-notes.md.
- The sweep on Ray: the same optimisation runs with 1 and with 2 workers (one rollout thread
  each), runs per minute and their ratio (target: close to 2 on 2 cores).
- The robot at scale: CPU seconds per optimisation run with the landed settings (no
  sleeping, a 0.15 m/s hand, 40 iterations of 16, patience 15) against today's (sleeping,
  0.25 m/s, 240,000 steps, patience 8), HLP and STO on the same fresh scenes; prints the ratio
  (target: at least 3) and both settings' strict successes.

Needs trained models (models/, from `dvc repro` or `hlp train`).

    python benchmarks/bench_deploy.py [--models models] [--mode corrected] [--scenes 50]
        [--runs 8] [--cheaper-scenes 4] [--only-cheaper]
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
from pipeline.deploy.tasks import Task, run_task
from pipeline.train.adapter import TrainedModels

NOTES_STEPS_PER_S = 13_400  # sto-notes.md: Jaco + 7 boxes, mujoco.rollout, 2 threads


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


def cheaper(models, q, scenes: int) -> None:
    """CPU seconds per run, the landed settings against today's, on fresh Gen I scenes."""
    from pipeline.deploy import world

    def one(scene, method, landed: bool):
        world.SLEEP, init.HAND_SPEED = (False, 0.15) if landed else (True, 0.25)
        problem, _ = init.start_problem(scene)
        first = init.hlp(problem, models, q) if method == "hlp" else init.straight_line(problem)
        per_rollout = int(first.steps.sum()) + problem.settle_steps
        params = (
            sto.StoParams(budget_steps=(1 + 40 * 16) * per_rollout, patience=15, threads=1)
            if landed
            else sto.StoParams(threads=1)
        )
        result = sto.optimise(problem, first.points, first.steps, params, np.random.default_rng(0))
        return result.cpu_seconds, result.strict_success

    totals = {True: [0.0, 0], False: [0.0, 0]}
    for i in range(scenes):
        scene = make_scene("generalisation_1", 202, i)
        for method in ("hlp", "sto"):
            for landed in (True, False):
                cpu, ok = one(scene, method, landed)
                totals[landed][0] += cpu
                totals[landed][1] += ok
    world.SLEEP, init.HAND_SPEED = True, 0.25
    (old, old_ok), (new, new_ok) = totals[True], totals[False]
    runs = 2 * scenes
    print(
        f"robot at scale: {runs} runs (HLP and STO on {scenes} fresh Gen I scenes), CPU per "
        f"run landed {old / runs:.1f} s ({old_ok} strict), today {new / runs:.1f} s "
        f"({new_ok} strict); ratio {old / new:.2f} (target: at least 3)"
    )


def sweep_rate(runs: int) -> None:
    """The same STO runs (at most 6 iterations each) with 1 and 2 tasks at once on one local
    Ray cluster of 2 CPUs, started and warmed up before the clock starts."""
    import ray

    settings = {
        "mode": "corrected",
        "samples": 16,
        "budget_steps": 90_000,  # about 6 iterations of 16 rollouts
        "noise": 0.3,
        "patience": 100,
        "wall_cap": 600.0,
        "update": "greedy",
    }
    tasks = [
        Task(make_scene("generalisation_1", 101, i).to_dict(), "sto", (101, i), f"bench{i}")
        for i in range(runs)
    ]
    rate = {}
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING", log_to_driver=False)
    warm = [Task(t.scene, "line", t.seed, t.key) for t in tasks[:2]]
    list(
        parallel.run_tasks(
            run_task,
            [(t,) for t in warm],
            workers=2,
            backend="ray",
            quiet=True,
            shared={"settings": settings},
        )
    )
    for workers in (1, 2):
        t0 = time.perf_counter()
        done = list(
            parallel.run_tasks(
                run_task,
                [(t,) for t in tasks],
                workers=workers,
                backend="ray",
                desc=f"{workers} worker(s)",
                shared={"settings": settings, "threads": 1},
            )
        )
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
    ap.add_argument("--cheaper-scenes", type=int, default=4, help="scenes of `cheaper`")
    ap.add_argument("--only-cheaper", action="store_true", help="only the landed-vs-today runs")
    args = ap.parse_args()
    models = TrainedModels(Path(args.models) / args.mode / "fold_0")
    if not args.only_cheaper:
        init_times(models, quirks(args.mode), args.scenes)
        rollout_rate()
        sweep_rate(args.runs)
    cheaper(models, quirks(args.mode), args.cheaper_scenes)
    print(f"code fingerprint (hlp) {cache.code_fingerprint('hlp')[:12]}")


if __name__ == "__main__":
    main()
