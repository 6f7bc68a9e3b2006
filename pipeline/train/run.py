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
import warnings
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from pipeline import parallel, schemas, tables
from pipeline.atomic import atomic_dir, claims
from pipeline.core.modes import MODES, quirks
from pipeline.errors import SourceError
from pipeline.params import TrainParams
from pipeline.train import learners as L
from pipeline.train import store
from pipeline.train.splits import fold_participants, make_splits

TABLES = {
    "gap": "examples_gap",
    "object": "examples_object",
    "path": "examples_path",
    "direction": "examples_direction",
    "arm": "examples_arm",
}


def fold_seed(seed: int, mode: str, fold: int) -> np.random.Generator:
    """An independent, reproducible stream per (mode, fold)."""
    return np.random.default_rng(np.random.SeedSequence([seed, list(MODES).index(mode), fold]))


def train_fold(
    seg_dir: str, out_dir: str, mode: str, fold: int, participants: list[str], params: TrainParams
) -> dict:
    """Train every learner of one mode and fold; save models and cards; return scores."""
    rng = fold_seed(params.seed, mode, fold)
    leaky = not quirks(mode).clean_validation
    out = Path(out_dir) / mode / f"fold_{fold}"
    summary = {}
    keep = (
        _demos_of_blocks(seg_dir, mode, participants, params)
        if quirks(mode).general_layout
        else None
    )
    for learner, table in TABLES.items():
        path = Path(seg_dir) / mode / f"{table}.parquet"
        schema = schemas.segment_tables(mode)[table]
        df = tables.read(path, schema, filters=[("participant", "in", participants)]).to_pandas()
        if keep is not None:
            df = df.merge(keep, on=["participant", "trial"])
        x = L.design(learner, df)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # GP hyper-parameters at their bounds, logged below
            if learner == "arm":
                fits = {
                    f"arm_{a}": L.train_arm(
                        x, df[f"next_{a}"].to_numpy(), rng, params.mc_splits, params.gp_active_set
                    )
                    for a in ("sh", "el")
                }
            elif learner == "direction":
                fits = {
                    learner: L.train_direction(
                        x, df["label"].to_numpy(), rng, leaky, params.mc_splits
                    )
                }
            else:
                cap = params.path_max_rows if learner == "path" else None
                fits = {
                    learner: L.train_binary(
                        x, df["label"].to_numpy(), rng, leaky, params.mc_splits, cap
                    )
                }
        for name, fit in fits.items():
            card = {
                "learner": name,
                "mode": mode,
                "fold": fold,
                "features": list(L.FEATURES[learner]),
                "classes": fit.classes,
                "training_participants": participants,
                "rows": fit.n_rows,
                "validation": fit.scores,
                "chosen_split": fit.chosen,
                "recipe": "leaky (balance, then split; Q26)"
                if leaky
                else "clean (split, then balance the training part)",
                "seed": params.seed,
            }
            store.save(fit.model, out / f"{name}.skops", card)
            summary[name] = {
                "rows": fit.n_rows,
                "chosen_split": fit.chosen,
                "validation": fit.scores[fit.chosen],
            }
    return summary


def _demos_of_blocks(seg_dir, mode: str, participants, params: TrainParams):
    """(participant, trial) of the general mode's segmented demos in `general_blocks`."""
    demos = tables.read(
        Path(seg_dir) / mode / "demos.parquet",
        schemas.LAYOUT_DEMOS,
        filters=[("participant", "in", participants)],
    ).to_pandas()
    chosen = demos[demos["block"].isin(params.general_blocks) & (demos["status"] == "segmented")]
    return chosen[["participant", "trial"]].drop_duplicates()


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
