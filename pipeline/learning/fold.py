"""One mode and fold of the train stage: the five learners on the given participants'
examples, saved with their cards (the recipe the train, select and curve stages share).

A fold is planned (`fold_fits`: its examples read and every random split drawn, in the
recipe's order, so the result does not depend on how the fits are run), its fits run as
independent tasks (`run_fit`, one Monte-Carlo split of one learner each), and it is
finished (`save_fold`: the kept split of every learner saved with its card). `train_fold`
does the three in this process.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import schemas, store, tables
from pipeline.core.modes import MODES, quirks
from pipeline.learning import learners as L
from pipeline.params import TrainParams

TABLES = {
    "gap": "examples_gap",
    "object": "examples_object",
    "path": "examples_path",
    "direction": "examples_direction",
    "arm": "examples_arm",
}


@dataclasses.dataclass(frozen=True, eq=False)
class Fit:
    """One task: split `index` of model `name` (a MODELS entry) of one mode and fold."""

    mode: str
    fold: int
    name: str
    index: int
    x: np.ndarray
    y: np.ndarray
    split: L.Split
    active_set: int
    validate: bool = True


def fold_seed(seed: int, mode: str, fold: int, stream: tuple[int, ...] = ()) -> np.random.Generator:
    """An independent, reproducible stream per (mode, fold), and per `stream` (a protocol's
    own key, every entry >= 1, so that it never meets the train stage's folds)."""
    if any(k < 1 for k in stream):
        raise ValueError(f"a stream key is made of positive integers, got {stream}")
    key = [seed, list(MODES).index(mode), fold, *stream]
    return np.random.default_rng(np.random.SeedSequence(key))


def fold_fits(
    seg_dir,
    mode: str,
    fold: int,
    participants,
    params: TrainParams,
    exclude: frozenset[tuple[str, int]] = frozenset(),
    stream: tuple[int, ...] = (),
) -> list[Fit]:
    """Every fit of one fold, its examples read and its splits drawn; the demos in `exclude`
    ((participant, trial)) left out of every learner's examples."""
    rng = fold_seed(params.seed, mode, fold, stream)
    leaky = not quirks(mode).clean_validation
    keep = (
        _demos_of_blocks(seg_dir, mode, participants, params)
        if quirks(mode).general_layout
        else None
    )
    fits = []
    for learner, table in TABLES.items():
        path = Path(seg_dir) / mode / f"{table}.parquet"
        schema = schemas.segment_tables(mode)[table]
        df = tables.read(path, schema, filters=[("participant", "in", participants)]).to_pandas()
        if keep is not None:
            df = df.merge(keep, on=["participant", "trial"])
        if exclude:
            pairs = pd.MultiIndex.from_arrays([df["participant"], df["trial"].astype(int)])
            df = df[~pairs.isin(list(exclude))]
        x = L.design(learner, df)
        if learner == "arm":
            targets = {f"arm_{a}": df[f"next_{a}"].to_numpy(dtype=float) for a in ("sh", "el")}
        else:
            targets = {learner: df["label"].to_numpy()}
        kind = {"arm": "arm", "direction": "direction"}.get(learner, "binary")
        caps = {"path": params.path_max_rows, "arm": params.arm_max_rows}
        cap = caps[learner].get(mode) if learner in caps else None
        for name, y in targets.items():
            splits = L.draw_splits(kind, y, rng, leaky, params.mc_splits, cap)
            fits += [
                Fit(mode, fold, name, i, x, y, s, params.gp_active_set)
                for i, s in enumerate(splits)
            ]
    return fits


def fold_inputs(seg_dir, mode: str) -> dict[str, str]:
    """{file: SHA-256} of the segment tables a mode's learners read (their cards' inputs)."""
    names = [*TABLES.values(), *(["demos"] if quirks(mode).general_layout else [])]
    return store.input_hashes(Path(seg_dir) / mode / f"{n}.parquet" for n in names)


def run_fit(fit: Fit):
    """One split's model and validation scores."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # L-BFGS at a bound: the kernel is on the card
        return L.fit_split(fit.x, fit.y, fit.split, fit.active_set, fit.validate)


def save_fold(
    out_dir, mode: str, fold: int, participants, params, done: dict, inputs: dict[str, str]
) -> dict:
    """Keep the chosen split of every model; save it with its card; return the summary.

    `done` maps each Fit to run_fit's (model, scores); `inputs` is `fold_inputs`.
    """
    leaky = not quirks(mode).clean_validation
    out = Path(out_dir) / mode / f"fold_{fold}"
    summary = {}
    for name in L.MODELS:
        fits = sorted((f for f in done if f.name == name), key=lambda f: f.index)
        scores = [done[f][1] for f in fits]
        chosen = L.choose(fits[0].split.kind, scores)
        learner = "arm" if name.startswith("arm_") else name
        y = fits[0].y
        classes = {"arm": [], "direction": sorted(set(y.tolist()))}.get(learner, [0, 1])
        card = {
            "learner": name,
            "mode": mode,
            "fold": fold,
            "features": list(L.FEATURES[learner]),
            "classes": classes,
            "training_participants": list(participants),
            "rows": len(y),
            "validation": scores,
            "chosen_split": chosen,
            "recipe": "leaky (balance, then split; Q26)"
            if leaky
            else "clean (split, then balance the training part)",
            "seed": params.seed,
            "inputs": inputs,
        }
        store.save(done[fits[chosen]][0], out / f"{name}.skops", card)
        summary[name] = {"rows": len(y), "chosen_split": chosen, "validation": scores[chosen]}
    return summary


def train_fold(
    seg_dir: str,
    out_dir: str,
    mode: str,
    fold: int,
    participants: list[str],
    params: TrainParams,
    validate: bool = True,
    exclude: frozenset[tuple[str, int]] = frozenset(),
    stream: tuple[int, ...] = (),
) -> dict:
    """Train every learner of one mode and fold in this process; save; return scores.
    `validate=False` skips scoring the validation rows where a learner has one split (a
    select stage's inner learners: nothing to choose, and their cards are not kept); the
    models are the same. `exclude` and `stream` as `fold_fits`."""
    fits = fold_fits(seg_dir, mode, fold, participants, params, exclude, stream)
    if not validate and params.mc_splits == 1:
        fits = [dataclasses.replace(f, validate=False) for f in fits]
    done = {fit: run_fit(fit) for fit in fits}
    return save_fold(out_dir, mode, fold, participants, params, done, fold_inputs(seg_dir, mode))


def _demos_of_blocks(seg_dir, mode: str, participants, params: TrainParams):
    """(participant, trial) of the general mode's segmented demos in `general_blocks`."""
    demos = tables.read(
        Path(seg_dir) / mode / "demos.parquet",
        schemas.LAYOUT_DEMOS,
        filters=[("participant", "in", participants)],
    ).to_pandas()
    chosen = demos[demos["block"].isin(params.general_blocks) & (demos["status"] == "segmented")]
    return chosen[["participant", "trial"]].drop_duplicates()
