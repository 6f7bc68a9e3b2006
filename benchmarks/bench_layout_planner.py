"""Benchmark: the planner's time per scene in the general mode (median, one core), by
obstacles and rows, with the paper's selection and with the learned one.

Target: at most 10 ms per scene (median) at 6 obstacles with the learned selection on (the
first target was 20 ms with the paper's), and no learner call per row pair (Cc is asked once
for every pair of consecutive rows). Plans seeded scattered scenes (random start and target,
2 to 12 obstacles of the VR sizes that do not overlap), the unstructured trials' kind. Needs
the general mode's models and selectors (models/general/fold_0, selectors/general/fold_0,
from `dvc repro`).

    python benchmarks/bench_layout_planner.py [--models models] [--selectors selectors]
        [--scenes 150]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from pipeline.core import arm
from pipeline.core import layout as lay
from pipeline.core.modes import quirks
from pipeline.core.planner import plan
from pipeline.learning.selector import FILE, LearnedSelector
from pipeline.models import TrainedModels

TARGET_MS = 10.0
FIRST_TARGET_MS = 20.0


def scattered_scene(rng: np.random.Generator, n: int) -> lay.Layout:
    """`n` non-overlapping obstacles (0.05-0.15 m wide, 0.05 m deep) between a random start
    on the near edge and a random target on the far side of the table."""
    obstacles: list[list[float]] = []
    while len(obstacles) < n:
        w = float(rng.choice([0.05, 0.10, 0.15]))
        w, d = (w, 0.05) if rng.random() < 0.7 else (0.05, w)
        box = [float(rng.uniform(-0.33, 0.33)), float(rng.uniform(-0.18, 0.12)), w, d]
        if all(
            abs(box[0] - o[0]) > (box[2] + o[2]) / 2 + 0.01
            or abs(box[1] - o[1]) > (box[3] + o[3]) / 2 + 0.01
            for o in obstacles
        ):
            obstacles.append(box)
    start = (float(rng.uniform(-0.2, 0.2)), -0.25)
    target = (float(rng.uniform(-0.25, 0.25)), float(rng.uniform(0.16, 0.2)))
    return lay.layout(obstacles, [f"o{k}" for k in range(n)], target, start)


def time_plans(scenes, models, selector=None) -> np.ndarray:
    q = quirks("general")
    times = []
    for scene in scenes:
        lengths, config, joints = arm.typical_start_state(scene.start)
        t0 = time.perf_counter()
        plan(scene, models, lengths, config, joints, q, selector=selector)
        times.append(time.perf_counter() - t0)
    return np.array(times) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=Path, default=Path("models"))
    ap.add_argument("--selectors", type=Path, default=Path("selectors"))
    ap.add_argument("--scenes", type=int, default=150)
    args = ap.parse_args()
    models = TrainedModels(args.models / "general" / "fold_0", "general")
    selectors = {"least collision": None}
    folder = args.selectors / "general" / "fold_0"
    if (folder / FILE).exists():
        selectors["learned"] = LearnedSelector(folder, "general")
    rng = np.random.default_rng(0)
    scenes = {n: [scattered_scene(rng, n) for _ in range(args.scenes)] for n in (2, 4, 6, 8, 12)}
    for name, selector in selectors.items():
        time_plans(scenes[6][:5], models, selector)  # warm up
        by_obstacles, all_scenes, all_times = {}, [], []
        for n, mine in scenes.items():
            times = time_plans(mine, models, selector)
            by_obstacles[n] = float(np.median(times))
            all_scenes += mine
            all_times.append(times)
            print(f"[{name}] {n:2d} obstacles: median {by_obstacles[n]:5.1f} ms per scene")
        times = np.concatenate(all_times)
        rows = np.array([s.rows for s in all_scenes])
        by_rows = {}
        for r in sorted(set(rows)):
            if (rows == r).sum() >= 10:
                by_rows[r] = float(np.median(times[rows == r]))
                print(
                    f"[{name}] {r} rows: median {by_rows[r]:5.1f} ms ({(rows == r).sum()} scenes)"
                )
        six = by_obstacles[6]
        print(
            f"[{name}] 6-obstacle median {six:.1f} ms   target {TARGET_MS:.0f} ms   ratio "
            f"{six / TARGET_MS:.2f}   (first target {FIRST_TARGET_MS:.0f} ms: ratio "
            f"{six / FIRST_TARGET_MS:.2f})"
        )
        print(f"[{name}] growth 2 -> 12 obstacles: ratio {by_obstacles[12] / by_obstacles[2]:.2f}")
        lo, hi = min(by_rows), max(by_rows)
        print(f"[{name}] growth {lo} -> {hi} rows: ratio {by_rows[hi] / by_rows[lo]:.2f}")


if __name__ == "__main__":
    main()
