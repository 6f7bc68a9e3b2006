"""Benchmark: segment the whole dataset (both modes); print wall time and its ratio to target.

Target: at most 30 s wall on this 2-core machine. Needs an ingest output
(default data/ingested, made by `dvc repro` or `hlp ingest`).

    python benchmarks/bench_segment.py [--in data/ingested] [--modes reference corrected]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.core import geometry as g
from pipeline.params import SegmentParams
from pipeline.segment.run import run

TARGET_S = 30.0


def lso_rate() -> float:
    """lso evaluations per second as the segment stage makes them: 49 segments a batch
    (one trial's path pairs), 9 rectangles."""
    rng = np.random.default_rng(0)
    rects = np.column_stack(
        [rng.uniform(-0.3, 0.3, 9), rng.uniform(-0.1, 0.1, 9), np.full(9, 0.1), np.full(9, 0.05)]
    )
    p_i = np.column_stack([rng.uniform(-0.3, 0.3, 49), np.full(49, -0.105)])
    p_f = np.column_stack([rng.uniform(-0.3, 0.3, 49), np.full(49, 0.055)])
    theta = np.arctan2(p_f[:, 1] - p_i[:, 1], p_f[:, 0] - p_i[:, 0])
    batches = 300
    t0 = time.perf_counter()
    for _ in range(batches):
        g.lso_batch(p_i, p_f, 0.025, 0.025, rects, theta, False)
    return batches * 49 / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--in", dest="inp", type=Path, default=Path("data/ingested"))
    ap.add_argument("--modes", nargs="+", default=["reference", "corrected"])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        report = run(
            SegmentParams(modes=tuple(args.modes), workers=2),
            args.inp,
            Path(tmp) / "seg",
            quiet=True,
        )
        wall = time.perf_counter() - t0
    for mode, r in report["modes"].items():
        print(
            f"{mode}: {r['segmented']} segmented, {r['rejected']} rejected, "
            f"{r['examples']['examples_path']['rows']} Cc examples"
        )
    print(
        f"segment wall ({len(args.modes)} modes) {wall:6.1f} s   target {TARGET_S:.0f} s   "
        f"ratio {wall / TARGET_S:.2f}"
    )
    rate = lso_rate()
    print(
        f"lso: {rate:,.0f} calls/s on one core; 86,000 calls (one mode) take {86_000 / rate:.1f} s"
    )


if __name__ == "__main__":
    main()
