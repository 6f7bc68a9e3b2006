"""The train stage: splits, then the five learners per mode and fold.

Outputs under `out`:
    splits.parquet                       participant -> train/test per fold (read by evaluate)
    <mode>/fold_<k>/<learner>.skops      gap, object, path, direction, arm_sh, arm_el
    <mode>/fold_<k>/<learner>.json       its card: features, classes, training participants,
                                         validation scores, chosen split, library versions
    report.json                          validation scores per mode, fold and learner
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from pipeline import parallel, schemas, tables
from pipeline.atomic import atomic_dir, claims
from pipeline.errors import SourceError
from pipeline.params import TrainParams
from pipeline.train.fold import TABLES, train_fold
from pipeline.train.splits import fold_participants, make_splits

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
    jobs = [(mode, k) for mode in modes for k in range(params.folds)]
    report: dict = {"protocol": params.protocol, "folds": params.folds, "modes": {}}
    with atomic_dir(out_dir, "train") as tmp:
        pq.write_table(splits, tmp / "splits.parquet")
        args = [
            (str(seg_dir), str(tmp), m, k, fold_participants(splits, k, "train"), params)
            for m, k in jobs
        ]
        done = parallel.run_tasks(
            train_fold, args, workers=params.workers, desc="train", unit="fold", quiet=quiet
        )
        results = {job[2:4]: summary for job, summary in done}
        for (mode, k), summary in sorted(results.items()):
            report["modes"].setdefault(mode, {})[f"fold_{k}"] = summary
        (tmp / "report.json").write_text(json.dumps(report, indent=2, default=float) + "\n")
    return report
