"""A learned selector's training rows: every element of every row of an inner group's plans,
planned by learners trained without that group (`group_candidates`), and their files
(`write_candidates`). The select and heldout stages share them."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pandas as pd

from pipeline.learning import selector as S
from pipeline.learning.fold import train_fold
from pipeline.models import TrainedModels
from pipeline.params import TrainParams
from pipeline.plan.harness import planned_candidates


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
    exclude: frozenset[tuple[str, int]] = frozenset(),
    stream: tuple[int, ...] = (),
) -> tuple[list[dict], list[dict]]:
    """(element rows, paper path rows) of every demo of `held`, planned by learners trained
    on `rest` only: every element of every row, its features and its agreement with the
    person; and the paper's candidate paths with their arm collision. The demos in
    `exclude` ((participant, trial)) are neither learned from nor planned; `stream` keys the
    inner learners' random stream (train.fold.fold_seed) beside the fold number."""
    inner = train.model_copy(update={"mc_splits": inner_mc_splits})
    inner_fold = 1000 + 10 * fold + group  # its own random stream (train.fold.fold_seed)
    elements, paths = [], []
    with tempfile.TemporaryDirectory(prefix="hlp-select-") as tmp:
        train_fold(seg_dir, tmp, mode, inner_fold, rest, inner, False, exclude, stream)
        models = TrainedModels(Path(tmp) / mode / f"fold_{inner_fold}", mode, inner_fold, held)
        planned = planned_candidates(ingest_dir, seg_dir, mode, held, models, exclude)
        for demo, p, agreements in planned:
            key = {"participant": demo.participant, "trial": demo.trial}
            opts = p.options
            paper = [set(row) for row in zip(*opts.paper_paths, strict=True)] or []
            for r, (features, agree) in enumerate(zip(opts.features, agreements, strict=True)):
                for i, (f, a) in enumerate(zip(features, agree, strict=True)):
                    elements.append(
                        {
                            **key,
                            "block": demo.block,
                            "group": group,
                            "row": r,
                            "element": i,
                            "paper": i in paper[r],
                            **dict(zip(S.FEATURES, f.tolist(), strict=True)),
                            "agreement": a,
                        }
                    )
            for k, (path, collision) in enumerate(
                zip(opts.paper_paths, p.path_collisions, strict=True)
            ):
                paths += [
                    {**key, "path": k, "row": r, "element": i, "collision": collision}
                    for r, i in enumerate(path)
                ]
    return elements, paths


def write_candidates(folder: Path, elements: list[dict], paths: list[dict]) -> None:
    """A fold's training rows, sorted: `S.ELEMENTS` and `S.PAPER_PATHS`."""
    order = ["participant", "trial", "row", "element"]
    pd.DataFrame(elements).sort_values(order).reset_index(drop=True).to_parquet(
        folder / S.ELEMENTS, index=False
    )
    columns = ["participant", "trial", "path", "row", "element", "collision"]
    pd.DataFrame(paths, columns=columns).sort_values([*order[:2], "path", "row"]).to_parquet(
        folder / S.PAPER_PATHS, index=False
    )
