"""The select stage: a learned path selector per (mode, fold) (`pipeline/train/selector.py`).

Outputs, under `out` (`selectors/` in dvc.yaml):
    <mode>/fold_<k>/selector.skops, .json   the selector and its card (inner groups,
                                            validation on the training participants)
    <mode>/fold_<k>/candidates.parquet      its training rows: every element of every row of
                                            every inner group's plans, features and agreement
                                            with the person
    <mode>/fold_<k>/paper_paths.parquet     the paper's candidate paths of those plans, with
                                            their arm collision
    report.json                             the cards' validation, per mode and fold
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pandas as pd

from pipeline import parallel
from pipeline.atomic import atomic_dir, claims
from pipeline.core.modes import quirks
from pipeline.errors import SourceError
from pipeline.evaluate.planning import planned_candidates
from pipeline.params import SelectParams, TrainParams
from pipeline.provenance import stamped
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
) -> tuple[list[dict], list[dict]]:
    """(element rows, paper path rows) of every demo of `held`, planned by learners trained
    on `rest` only: every element of every row, its features and its agreement with the
    person; and the paper's candidate paths with their arm collision."""
    inner = train.model_copy(update={"mc_splits": inner_mc_splits})
    inner_fold = 1000 + 10 * fold + group  # its own random stream (train.fold.fold_seed)
    elements, paths = [], []
    with tempfile.TemporaryDirectory(prefix="hlp-select-") as tmp:
        train_fold(seg_dir, tmp, mode, inner_fold, rest, inner, validate=False)
        models = TrainedModels(Path(tmp) / mode / f"fold_{inner_fold}", mode, inner_fold, held)
        for demo, p, agreements in planned_candidates(ingest_dir, seg_dir, mode, held, models):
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
        for mode in sorted(params.modes, key=lambda m: not quirks(m).general_layout)
        for k in range(folds)
        for g, held, rest in S.held_out(groups[k])
    ]  # the general mode's (longest: it plans every block) first, so no core idles at the end
    rows: dict[tuple[str, int], tuple[list, list]] = {}
    for job, (elements, paths) in parallel.run_tasks(
        group_candidates, jobs, workers=params.workers, desc="select", unit="group", quiet=quiet
    ):
        mine = rows.setdefault((job[2], job[3]), ([], []))
        mine[0].extend(elements)
        mine[1].extend(paths)
    report: dict = {"modes": {}}
    with atomic_dir(out_dir, "select") as tmp:
        fits = []
        for (mode, k), (elements, paths) in sorted(rows.items()):
            folder = tmp / mode / f"fold_{k}"
            folder.mkdir(parents=True)
            write_candidates(folder, elements, paths)
            fits.append((str(folder), mode, k, groups[k], params))
        for job, card in parallel.run_tasks(
            fit_selector, fits, workers=params.workers, desc="selectors", unit="fold", quiet=quiet
        ):
            report["modes"].setdefault(job[1], {})[f"fold_{job[2]}"] = card["validation"]
        report["modes"] = {m: dict(sorted(f.items())) for m, f in sorted(report["modes"].items())}
        text = json.dumps(stamped(report), indent=2, allow_nan=False)
        (tmp / "report.json").write_text(text + "\n")
    return report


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


def fit_selector(folder: str, mode: str, fold: int, groups, params: SelectParams) -> dict:
    """Choose, fit and save one fold's selector from its training rows; its card."""
    return S.save(Path(folder), mode, fold, groups, params)
