"""The train stage: splits, then the five learners per mode and fold, every Monte-Carlo split
of every learner an independent task (on a local pool, or on Ray: `train.backend`).

Outputs under `out`:
    splits.parquet                       participant -> train/test per fold (read by evaluate)
    <mode>/fold_<k>/<learner>.skops      gap, object, path, direction, arm_sh, arm_el
    <mode>/fold_<k>/<learner>.json       its card: features, classes, training participants,
                                         validation scores, chosen split, library versions
    report.json                          validation scores per mode, fold and learner
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from pipeline import parallel, schemas, store, tables
from pipeline.atomic import atomic_dir, claims
from pipeline.errors import SourceError
from pipeline.learning.fold import TABLES, fold_fits, fold_inputs, run_fit, save_fold
from pipeline.paramfile import overrides, read
from pipeline.params import SegmentParams, TrainParams
from pipeline.provenance import stamped
from pipeline.splits import fold_participants, make_splits

__all__ = ["TABLES", "run"]


@claims("train", out="out_dir", inputs=("seg_dir",))
def run(params: TrainParams, seg_dir, out_dir, modes: tuple[str, ...], quiet: bool = False):
    """Write the splits, train every (mode, fold); return the report."""
    seg_dir = Path(seg_dir)
    for mode in modes:
        if not (seg_dir / mode / "examples_gap.parquet").exists():
            raise SourceError(f"'{seg_dir}' has no {mode} examples; run `hlp segment` first")
    demos = tables.read(
        seg_dir / modes[0] / "demos.parquet", schemas.DEMOS, columns=["participant"]
    )
    people = sorted(set(demos.column("participant").to_pylist()))
    if params.protocol == "paper" and params.train_participants >= len(people):
        raise SourceError(
            f"{len(people)} participants cannot give {params.train_participants}"
            " training participants per fold"
        )
    splits = make_splits(
        people,
        params.protocol,
        params.folds,
        params.train_participants,
        np.random.default_rng(params.seed),
    )
    report: dict = {
        "protocol": params.protocol,
        "folds": params.folds,
        "train": params.model_dump(mode="json", exclude=store.TRAINED_WITH_EXCLUDES),
        "modes": {},
    }
    folds = {
        (m, k): fold_participants(splits, k, "train") for m in modes for k in range(params.folds)
    }
    with atomic_dir(out_dir, "train") as tmp:
        pq.write_table(splits, tmp / "splits.parquet")
        fits = [f for (m, k), who in folds.items() for f in fold_fits(seg_dir, m, k, who, params)]
        fits.sort(key=lambda f: _COST[f.name], reverse=True)  # longest first: a short tail
        waiting = {key: sum(f.mode == key[0] and f.fold == key[1] for f in fits) for key in folds}
        done: dict = {key: {} for key in folds}
        inputs = {m: fold_inputs(seg_dir, m) for m in modes}
        results = {}
        for (fit,), result in parallel.run_tasks(
            run_fit,
            [(f,) for f in fits],
            workers=params.workers,
            backend=params.backend,
            address=params.ray_address,
            desc="train",
            unit="fit",
            quiet=quiet,
        ):
            key = (fit.mode, fit.fold)
            done[key][fit] = result
            if len(done[key]) == waiting[key]:  # the fold is complete: save it, free it
                results[key] = save_fold(
                    tmp, *key, folds[key], params, done.pop(key), inputs[key[0]]
                )
        for (mode, k), summary in sorted(results.items()):
            report["modes"].setdefault(mode, {})[f"fold_{k}"] = summary
        text = json.dumps(stamped(report), indent=2, default=float)
        (tmp / "report.json").write_text(text + "\n")
    return report


# Relative time of one fit (measured on a corrected fold): the order tasks are started in.
_COST = {"path": 13.0, "arm_sh": 1.1, "arm_el": 1.1, "object": 0.35, "gap": 0.1, "direction": 0.05}


def main(args) -> int:
    """`hlp` train: its options are declared in `pipeline/stages.py`."""
    params = read(TrainParams, args.params, overrides(args, "workers"))
    modes = read(SegmentParams, args.params).modes
    t0 = time.perf_counter()
    report = run(params, args.inp, args.out, modes, quiet=args.quiet)
    if args.rrd:
        from pipeline.train.run import TABLES
        from pipeline.train.view import save_recording

        save_recording(args.rrd, args.out, args.inp, modes, TABLES)
    for mode, folds in report["modes"].items():
        for fold, learners in folds.items():
            v = {
                k: round(x["validation"].get("total", x["validation"].get("rmse")), 3)
                for k, x in learners.items()
            }
            print(f"train [{mode} {fold}]: validation {json.dumps(v)}", file=sys.stderr)
    print(f"train: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
