"""Benchmark: HLP planner time per scene (median, one core) and its growth with objects.

Targets: at most 5 ms per scene (median, one core), the learned selector included, flat in
the number of objects (the first target was 20 ms). Plans seeded synthetic two-row scenes
with 4 to 10 obstacles. Needs trained models (models/, from `dvc repro` or `hlp train`) and,
for the learned selection, the selectors (selectors/, `hlp select`).

    python benchmarks/bench_planner.py [--models models] [--mode corrected] [--scenes 200]
        [--selectors selectors]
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
from pipeline.core import taskspace as ts
from pipeline.core.modes import quirks
from pipeline.core.planner import plan
from pipeline.learning.selector import LearnedSelector
from pipeline.models import TrainedModels

TARGET_MS = 5.0
FIRST_TARGET_MS = 20.0


def synthetic_scene(rng: np.random.Generator, per_row: int) -> ts.Scene:
    """Two rows of `per_row` non-overlapping obstacles (widths 0.05-0.15 m) on the table."""
    obstacles = []
    for z in (-0.105, 0.055):
        widths = rng.choice([0.05, 0.10, 0.15], per_row)
        free = 0.74 - widths.sum() - 0.01 * (per_row + 1)
        cuts = np.sort(rng.uniform(0, max(free, 0), per_row))
        x = -0.37 + 0.01
        gaps = np.diff(np.concatenate([[0], cuts]))
        for w, gap in zip(widths, gaps, strict=True):
            x += gap
            obstacles.append([x + w / 2, z, w, 0.05])
            x += w + 0.01
    names = [f"o{k}" for k in range(len(obstacles))]
    return ts.planning_scene(obstacles, names, (0.0, 0.175), (0.0, -0.25), row_y=(-0.105, 0.055))


def time_plans(scenes, models, q, selector=None) -> np.ndarray:
    lengths = arm.ArmLengths(0.185, 0.238)
    joints = {
        "neck": np.array([0.0, -0.567]),
        "shoulder": np.array([0.138, -0.567]),
        "elbow": np.array([0.094, -0.438]),
        "hand": np.array([0.0, -0.25]),
    }
    config = arm.configuration(joints["hand"], joints["elbow"], joints["shoulder"], joints["neck"])
    times = []
    for scene in scenes:
        t0 = time.perf_counter()
        plan(scene, models, lengths, config, joints, q, selector=selector)
        times.append(time.perf_counter() - t0)
    return np.array(times) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=Path, default=Path("models"))
    ap.add_argument("--mode", default="corrected")
    ap.add_argument("--scenes", type=int, default=200)
    ap.add_argument("--selectors", type=Path, default=Path("selectors"))
    args = ap.parse_args()
    models = TrainedModels(args.models / args.mode / "fold_0")
    q = quirks(args.mode)
    selectors = {"least collision": None}
    folder = args.selectors / args.mode / "fold_0"
    if (folder / "selector.skops").exists():
        selectors["learned"] = LearnedSelector(folder, args.mode)
    rng = np.random.default_rng(0)
    scenes = {k: [synthetic_scene(rng, k) for _ in range(args.scenes)] for k in (2, 3, 4, 5)}
    for name, selector in selectors.items():
        time_plans(scenes[3][:3], models, q, selector)  # warm up
        results = {k: np.median(time_plans(s, models, q, selector)) for k, s in scenes.items()}
        for per_row, ms in results.items():
            print(f"[{name}] {2 * per_row:2d} obstacles: median {ms:5.1f} ms per scene")
        base = results[3]
        print(
            f"[{name}] 6-obstacle median {base:.1f} ms   target {TARGET_MS:.0f} ms   ratio "
            f"{base / TARGET_MS:.2f}   (first target {FIRST_TARGET_MS:.0f} ms: ratio "
            f"{base / FIRST_TARGET_MS:.2f})"
        )
        print(f"[{name}] growth 4 -> 10 obstacles: ratio {results[5] / results[2]:.2f}")


if __name__ == "__main__":
    main()
