"""Cross-participant splits (docs/algorithm.md §7.1), as data: participant -> role per fold.

`paper`: `n_folds` random draws of `n_train` of the participants (without replacement within a
draw, distinct draws); the test set is the rest, so test sets may overlap across folds, as
the authors did. `groupkfold`: `n_folds` disjoint test groups covering every participant.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from pipeline import schemas, tables
from pipeline.errors import SourceError

PROTOCOLS = ("paper", "groupkfold")


def make_splits(
    participants: list[str], protocol: str, n_folds: int, n_train: int, rng: np.random.Generator
) -> pa.Table:
    """The split table: one row per (fold, participant) with role 'train' or 'test'."""
    people = sorted(participants)
    if protocol not in PROTOCOLS:
        raise ValueError(f"unknown protocol {protocol!r}; valid: {PROTOCOLS}")
    folds: list[set[str]] = []
    if protocol == "paper":
        if not 0 < n_train < len(people):
            raise ValueError(f"n_train {n_train} must be between 1 and {len(people) - 1}")
        seen: set[tuple[str, ...]] = set()
        while len(folds) < n_folds:
            draw = tuple(sorted(rng.choice(people, n_train, replace=False)))
            if draw not in seen:
                seen.add(draw)
                folds.append(set(people) - set(draw))
    else:
        if n_folds > len(people):
            raise ValueError(f"{n_folds} folds need at least {n_folds} participants")
        order = rng.permutation(people)
        folds = [set(part) for part in np.array_split(order, n_folds)]
    rows = [
        {"fold": k, "participant": p, "role": "test" if p in test else "train"}
        for k, test in enumerate(folds)
        for p in people
    ]
    return schemas.conform(pa.Table.from_pylist(rows, schemas.SPLITS), schemas.SPLITS, "splits")


def fold_participants(splits: pa.Table, fold: int, role: str) -> list[str]:
    """Participants of one role ('train' or 'test') in one fold."""
    rows = splits.to_pylist()
    return sorted(r["participant"] for r in rows if r["fold"] == fold and r["role"] == role)


def read_splits(models_dir) -> tuple[pa.Table, int]:
    """The train stage's `splits.parquet` under `models_dir`, validated, and its fold count;
    SourceError when the train stage has not run there."""
    path = Path(models_dir) / "splits.parquet"
    if not path.exists():
        raise SourceError(f"'{models_dir}' holds no splits.parquet; run `hlp train` first")
    splits = tables.read(path, schemas.SPLITS)
    return splits, int(max(splits.column("fold").to_pylist())) + 1
