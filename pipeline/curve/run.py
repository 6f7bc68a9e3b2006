"""The learning curve: s_HLP on unseen participants against the number of training
participants, with the paper's least-collision selection and the learned one.

Each point (size n, draw d) tests on fold f = d mod folds's test participants. It draws n of
that fold's training participants (seeded by size and draw), trains the five learners on
them with the train stage's recipe, trains a selector on nested inner groups of the same n
(`select.run.group_candidates`), and plans the test participants' demos with both
selections (`evaluate.planning.evaluate_fold`). A point of all the fold's training
participants is the fold itself: the train stage's learners and the select stage's selector
of fold f (the same recipe on the same people), planned, not trained again.

Outputs: `<out>/points.parquet` (one row per point and selection), `<reports>/learning_curve.csv`
(a DVC plot), `.json` and `.png`.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import parallel, store
from pipeline.atomic import atomic_dir, atomic_file, claims
from pipeline.errors import SourceError
from pipeline.learning import selector as S
from pipeline.learning.fold import train_fold
from pipeline.paramfile import overrides, read
from pipeline.params import CurveParams, SelectParams, TrainParams
from pipeline.plan.candidates import group_candidates, write_candidates
from pipeline.plan.harness import evaluate_fold
from pipeline.provenance import stamped
from pipeline.splits import fold_participants, read_splits

SELECTIONS = {"hlp": "least collision", "hlp_learned": "learned"}


def curve_point(
    ingest_dir: str,
    seg_dir: str,
    mode: str,
    size: int,
    draw: int,
    fold: int,
    pool: list[str],
    test: list[str],
    seed: int,
    train: TrainParams,
    select: SelectParams,
    models_dir: str | None = None,
    selectors_dir: str | None = None,
) -> list[dict]:
    """One point: rows (size, draw, fold, selection, s_HLP over the test trials).

    Given `models_dir` and `selectors_dir` (the train and select stages' outputs, for a point
    of the whole pool: `_whole_fold`), it plans with fold `fold`'s own learners and selector.
    """
    rng = np.random.default_rng([seed, size, draw])
    people = sorted(str(p) for p in rng.choice(sorted(pool), size, replace=False))
    if selectors_dir is not None:
        args = (ingest_dir, seg_dir, models_dir, mode, fold, test, selectors_dir)
        return _rows(size, draw, fold, people, pd.DataFrame(evaluate_fold(*args)))
    point = 2000 + 100 * size + draw  # its own random stream (train.fold.fold_seed)
    with tempfile.TemporaryDirectory(prefix="hlp-curve-") as tmp:
        models, selectors = Path(tmp) / "models", Path(tmp) / "selectors"
        train_fold(seg_dir, str(models), mode, point, people, train)
        groups = S.inner_groups(people, min(select.inner_groups, size), select.seed, point)
        elements, paths = [], []
        for g, held, rest in S.held_out(groups):
            e, p = group_candidates(
                ingest_dir, seg_dir, mode, point, g, held, rest, train, select.inner_mc_splits
            )
            elements, paths = elements + e, paths + p
        folder = selectors / mode / f"fold_{point}"
        folder.mkdir(parents=True)
        write_candidates(folder, elements, paths)
        S.save(folder, mode, point, groups, select)
        trials = pd.DataFrame(
            evaluate_fold(ingest_dir, seg_dir, str(models), mode, point, test, str(selectors))
        )
    return _rows(size, draw, fold, people, trials)


def _whole_fold(size: int, pool, mode: str, fold: int, selectors_dir) -> bool:
    """Whether a point is fold `fold` itself: all its training participants, and the select
    stage made that fold's selector."""
    if selectors_dir is None or size != len(pool):
        return False
    return (Path(selectors_dir) / mode / f"fold_{fold}" / S.ELEMENTS).exists()


def _rows(size: int, draw: int, fold: int, people: list[str], trials: pd.DataFrame) -> list[dict]:
    """A point's rows: s_HLP of each selection over its test trials."""
    return [
        {
            "size": size,
            "draw": draw,
            "fold": fold,
            "selection": SELECTIONS[method],
            "s_hlp": float(part["s_hlp"].mean()),
            "trials": len(part),
            "training_participants": ",".join(people),
        }
        for method, part in trials.groupby("method")
        if method in SELECTIONS
    ]


@claims("curve", out="out_dir", inputs=("ingest_dir", "seg_dir", "models_dir", "selectors_dir"))
def run(
    params: CurveParams,
    train: TrainParams,
    select: SelectParams,
    ingest_dir,
    seg_dir,
    models_dir,
    out_dir,
    reports_dir,
    quiet: bool = False,
    selectors_dir=None,
) -> dict:
    """Every (size, draw) point in parallel; the points table, the curve's report and plot.

    `selectors_dir` (the select stage's output): the points of a whole fold use that fold's
    trained learners and selector (`curve_point`)."""
    splits, folds = read_splits(models_dir)
    jobs, skipped = [], []
    for size in params.sizes:
        for draw in range(params.draws):
            fold = draw % folds
            pool = fold_participants(splits, fold, "train")
            if size > len(pool):
                skipped.append(size)
                continue
            test = fold_participants(splits, fold, "test")
            where = (str(ingest_dir), str(seg_dir), params.mode)
            whole = _whole_fold(size, pool, params.mode, fold, selectors_dir)
            stages = (str(models_dir), str(selectors_dir)) if whole else (None, None)
            jobs.append((*where, size, draw, fold, pool, test, params.seed, train, select, *stages))
    if not jobs:
        raise SourceError(f"no curve size fits the folds' training participants {params.sizes}")
    # the longest first (a point trains in time growing with its size; a whole fold, given
    # its stages' folders, is only planned), so that the last points to finish are short ones
    jobs.sort(key=lambda job: 0 if job[-1] is not None else -job[3])
    rows = []
    for _, point in parallel.run_tasks(
        curve_point, jobs, workers=params.workers, desc="curve", unit="point", quiet=quiet
    ):
        rows += point
    df = pd.DataFrame(rows).sort_values(["size", "draw", "selection"]).reset_index(drop=True)
    summary = df.groupby(["selection", "size"])["s_hlp"].agg(["mean", "std", "count"]).reset_index()
    report = {
        "mode": params.mode,
        "draws": params.draws,
        "skipped_sizes": sorted(set(skipped)),
        "points": [
            {k: (None if pd.isna(v) else v) for k, v in r.items()}
            for r in summary.to_dict("records")
        ],
    }
    with atomic_dir(out_dir, "curve") as tmp:
        df.to_parquet(tmp / "points.parquet", index=False)
    reports_dir = Path(reports_dir)
    reports_dir.mkdir(parents=True, exist_ok=True)
    wide = df.pivot_table(index=["size", "draw"], columns="selection", values="s_hlp")
    with atomic_file(reports_dir / "learning_curve.csv") as tmp:
        wide.reset_index().rename(columns=lambda c: str(c).replace(" ", "_")).round(6).to_csv(
            tmp, index=False
        )
    with atomic_file(reports_dir / "learning_curve.json") as tmp:
        tmp.write_text(json.dumps(stamped(report), indent=2, allow_nan=False) + "\n")
    _plot(df, params.mode, reports_dir / "learning_curve.png")
    return report


def _plot(df: pd.DataFrame, mode: str, path: Path) -> None:
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for selection, part in df.groupby("selection"):
        ax.scatter(part["size"], part["s_hlp"], alpha=0.5)
        mean = part.groupby("size")["s_hlp"].mean()
        ax.plot(mean.index, mean.to_numpy(), marker="o", label=f"{selection} selection")
    ax.set_xlabel("training participants")
    ax.set_ylabel("s_HLP on the fold's unseen test participants")
    ax.set_ylim(0, 1)
    ax.set_title(f"Learning curve ({mode} mode; dots: draws, line: mean)")
    ax.legend(loc="lower right")
    fig.tight_layout()
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


def main(args) -> int:
    """`hlp` curve: its options are declared in `pipeline/stages.py`."""
    params = read(CurveParams, args.params, overrides(args, "workers"))
    train, select = read(TrainParams, args.params), read(SelectParams, args.params)
    store.check_trained_with(args.models, train)  # the models are of these settings
    t0 = time.perf_counter()
    report = run(
        params,
        train,
        select,
        args.ingest,
        args.segmented,
        args.models,
        args.out,
        args.reports,
        args.quiet,
        args.selectors,
    )
    for p in report["points"]:
        print(
            f"curve [{report['mode']} {p['selection']}]: {p['size']} training participants, "
            f"s_HLP {p['mean']:.3f} over {p['count']} draws",
            file=sys.stderr,
        )
    print(f"curve: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
