"""The select stage: a learned path selector per (mode, fold) (`pipeline/train/selector.py`).

Outputs, under `out` (`selectors/` in dvc.yaml):
    <mode>/fold_<k>/selector.skops, .json   the selector and its card (inner groups,
                                            validation on the training participants)
    <mode>/fold_<k>/candidates.parquet      its training rows: every candidate path of
                                            every inner group's plans, features and s_HLP
    report.json                             the cards' validation, per mode and fold
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pandas as pd

from pipeline import parallel
from pipeline.atomic import atomic_dir, claims
from pipeline.errors import SourceError
from pipeline.evaluate.planning import planned_candidates
from pipeline.params import SelectParams, TrainParams
from pipeline.train import selector as S
from pipeline.train.adapter import TrainedModels
from pipeline.train.fold import train_fold
from pipeline.train.splits import fold_participants, read_splits


def group_candidates(
    ingest_dir: str,
    seg_dir: str,
    mode: str,
    fold: int,
    group: int,
    held: list[str],
    rest: list[str],
    train: TrainParams,
    inner_mc_splits: int,
) -> list[dict]:
    """Rows of every candidate path HLP plans for `held`'s demos with learners trained on
    `rest` only."""
    inner = train.model_copy(update={"mc_splits": inner_mc_splits})
    inner_fold = 1000 + 10 * fold + group  # its own random stream (train.fold.fold_seed)
    rows = []
    with tempfile.TemporaryDirectory(prefix="hlp-select-") as tmp:
        train_fold(seg_dir, tmp, mode, inner_fold, rest, inner)
        models = TrainedModels(Path(tmp) / mode / f"fold_{inner_fold}", mode)
        for p, trial, result, s_hlp in planned_candidates(ingest_dir, seg_dir, mode, held, models):
            for k, features in enumerate(result.candidate_features):
                rows.append(
                    {
                        "participant": p,
                        "trial": trial,
                        "group": group,
                        "candidate": k,
                        **dict(zip(S.FEATURES, features, strict=True)),
                        "s_hlp": s_hlp[k],
                    }
                )
    return rows


@claims("select", out="out_dir", inputs=("ingest_dir", "seg_dir", "models_dir"))
def run(
    params: SelectParams,
    train: TrainParams,
    ingest_dir,
    seg_dir,
    models_dir,
    out_dir,
    quiet: bool = False,
) -> dict:
    """Generate every inner group's candidates (in parallel), fit and save each selector."""
    splits, folds = read_splits(models_dir)
    for mode in params.modes:
        if not (Path(seg_dir) / mode / "demos.parquet").exists():
            raise SourceError(f"'{seg_dir}' has no {mode} demos; run `hlp segment` first")
    groups = {
        k: S.inner_groups(
            fold_participants(splits, k, "train"), params.inner_groups, params.seed, k
        )
        for k in range(folds)
    }
    jobs = [
        (
            str(ingest_dir),
            str(seg_dir),
            mode,
            k,
            g,
            held,
            rest,
            train,
            params.inner_mc_splits,
        )
        for mode in params.modes
        for k in range(folds)
        for g, held, rest in S.held_out(groups[k])
    ]
    rows: dict[tuple[str, int], list[dict]] = {}
    for job, result in parallel.run_tasks(
        group_candidates, jobs, workers=params.workers, desc="select", unit="group", quiet=quiet
    ):
        rows.setdefault((job[2], job[3]), []).extend(result)
    report: dict = {"modes": {}}
    with atomic_dir(out_dir, "select") as tmp:
        for (mode, k), fold_rows in sorted(rows.items()):
            df = pd.DataFrame(fold_rows).sort_values(["group", "participant", "trial", "candidate"])
            df = df.reset_index(drop=True)
            folder = tmp / mode / f"fold_{k}"
            folder.mkdir(parents=True)
            df.to_parquet(folder / "candidates.parquet", index=False)
            card = S.save(df, folder, mode, k, groups[k], params)
            report["modes"].setdefault(mode, {})[f"fold_{k}"] = card["validation"]
        (tmp / "report.json").write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
    return report
