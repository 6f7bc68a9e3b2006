"""One mode and fold of the train stage: the five learners on the given participants' examples,
saved with their cards (the recipe the train and select stages share)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from pipeline import schemas, tables
from pipeline.core.modes import MODES, quirks
from pipeline.params import TrainParams
from pipeline.train import learners as L
from pipeline.train import store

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
