"""`hlp export`: the ingested trials in another tool's format (LeRobot v3.0: `lerobot.py`)."""

from __future__ import annotations

import sys
import time

from pipeline.export.lerobot import export


def main(args) -> int:
    """`hlp` export: its options are declared in `pipeline/stages.py`."""
    from pipeline.splits import read_splits

    splits = read_splits(args.splits)[0] if args.splits else None
    t0 = time.perf_counter()
    summary = export(args.inp, args.out, splits, workers=args.workers, quiet=args.quiet)
    print(
        f"export {args.format}: {summary.episodes} episodes, {summary.frames} frames, "
        f"{summary.tasks} tasks in {summary.files} data files to {args.out}; "
        f"{time.perf_counter() - t0:.1f} s",
        file=sys.stderr,
    )
    return 0
