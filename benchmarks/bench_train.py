"""Benchmark: the train stage's wall time on the real segmented data, against its target.

Target: at most 3 minutes on this machine (2 cores), the reference and corrected modes,
with the path learner (Cc) trained on all its rows. Runs the train stage itself (every
Monte-Carlo split of every learner one task) into a temporary folder and prints the time,
the fits per minute and the ratio to the target; `--modes` adds the general mode, which
the stage also trains. Needs data/segmented (`dvc repro segment`).

    python benchmarks/bench_train.py [--segmented data/segmented]
        [--modes reference corrected] [--path-max-rows N] [--workers 2]

(params.yaml's other train settings apply; its per-mode caps are replaced by --path-max-rows.)
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from pipeline.paramfile import read
from pipeline.params import TrainParams
from pipeline.train.run import run

TARGET_S = 180.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segmented", type=Path, default=Path("data/segmented"))
    parser.add_argument("--modes", nargs="+", default=["reference", "corrected"])
    parser.add_argument(
        "--path-max-rows", type=int, default=None, help="cap Cc's rows in every mode (default: all)"
    )
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    params = read(
        TrainParams,
        "params.yaml",
        {
            "path_max_rows": {m: args.path_max_rows for m in args.modes if args.path_max_rows},
            "workers": args.workers,
        },
    )
    with tempfile.TemporaryDirectory(prefix="hlp-bench-train-") as tmp:
        start = time.perf_counter()
        report = run(params, args.segmented, Path(tmp) / "models", tuple(args.modes))
        seconds = time.perf_counter() - start
    folds = sum(len(f) for f in report["modes"].values())
    cap = "all rows" if args.path_max_rows is None else f"capped at {args.path_max_rows}"
    print(
        f"train, modes {' '.join(args.modes)} ({folds} folds, Cc on {cap},"
        f" {args.workers} workers): {seconds:.0f} s;"
        f" ratio to the {TARGET_S:.0f} s target {seconds / TARGET_S:.2f}"
    )


if __name__ == "__main__":
    main()
