"""Benchmark: what bounds the train, select and curve stages, measured on the real data.

- train: every fit of fold 0 of each mode (each Monte-Carlo split of each learner, the
  stage's own tasks, on the stage's pool), its CPU seconds summed per learner; times the
  folds and over the cores, the stage's floor when nothing but the fits ran. The Table I
  modes' Cc (libsvm) and Ra (the GP's Cholesky) are the paper's recipe: no reuse removes them.
- select: one inner group per mode, its learners' training against its planning (the
  candidates of the held-out group), times the stage's groups and over the cores.
- curve: one point of `--size` participants: its learners (the train recipe), its nested
  selector's inner groups and its test planning, apart.

Needs data/segmented, models and data/ingested (`dvc repro`). Prints CPU seconds and the
wall-second floors they imply on `--cores` cores.

    python benchmarks/bench_floors.py [--parts train select curve] [--size 9] [--cores 2]
"""

from __future__ import annotations

import argparse
import collections
import tempfile
import time
from pathlib import Path

from pipeline import parallel
from pipeline.learning import learners as L
from pipeline.learning import selector as S
from pipeline.learning.fold import fold_fits, run_fit, train_fold
from pipeline.models import TrainedModels
from pipeline.paramfile import read
from pipeline.params import CurveParams, SegmentParams, SelectParams, TrainParams
from pipeline.plan.harness import evaluate_fold, planned_candidates
from pipeline.splits import fold_participants, read_splits

INGEST, SEGMENTED, MODELS = "data/ingested", "data/segmented", "models"


def _timed_fit(fit) -> tuple[str, str, float]:
    """(mode, model name, CPU s) of one fit, run as the train stage runs it."""
    t0 = time.process_time()
    run_fit(fit)
    return fit.mode, fit.name, time.process_time() - t0


def train_floor(train: TrainParams, modes, cores: int) -> None:
    splits, folds = read_splits(MODELS)
    who = fold_participants(splits, 0, "train")
    fits = [f for m in modes for f in fold_fits(SEGMENTED, m, 0, who, train)]
    cpu: dict = collections.defaultdict(float)
    for _, (mode, name, seconds) in parallel.run_tasks(
        _timed_fit, [(f,) for f in fits], workers=train.workers, desc="fits", unit="fit"
    ):
        cpu[mode, name] += seconds
    print(f"train: fold 0's fits, CPU s ({train.mc_splits} splits a learner)")
    print(f"{'mode':10s} " + " ".join(f"{n:>8s}" for n in L.MODELS) + f" {'fold':>8s}")
    total = paper = 0.0
    for mode in modes:
        row = [cpu[mode, n] for n in L.MODELS]
        print(f"{mode:10s} " + " ".join(f"{v:8.1f}" for v in row) + f" {sum(row):8.1f}")
        total += sum(row) * folds
        if mode in ("reference", "corrected"):
            paper += (cpu[mode, "path"] + cpu[mode, "arm_sh"] + cpu[mode, "arm_el"]) * folds
    print(
        f"train floor: {total:.0f} CPU s for {folds} folds = {total / cores:.0f} s on {cores}"
        f" cores; of it the Table I modes' Cc and Ra (the paper's recipe) {paper / cores:.0f} s"
    )


def select_floor(train: TrainParams, select: SelectParams, cores: int) -> None:
    splits, folds = read_splits(MODELS)
    pool = fold_participants(splits, 0, "train")
    groups = S.inner_groups(pool, select.inner_groups, select.seed, 0)
    _, held, rest = next(iter(S.held_out(groups)))
    inner = train.model_copy(update={"mc_splits": select.inner_mc_splits, "workers": 1})
    total_fit = total_plan = 0.0
    for mode in select.modes:
        with tempfile.TemporaryDirectory(prefix="hlp-floor-") as tmp:
            t0 = time.process_time()
            train_fold(SEGMENTED, tmp, mode, 1000, rest, inner)
            fit = time.process_time() - t0
            models = TrainedModels(Path(tmp) / mode / "fold_1000", mode, 1000, held)
            t0 = time.process_time()
            n = sum(1 for _ in planned_candidates(INGEST, SEGMENTED, mode, held, models))
            plan = time.process_time() - t0
        print(f"select [{mode}]: one inner group: learners {fit:.1f} CPU s, {n} demos planned"
              f" {plan:.1f} CPU s")  # fmt: skip
        total_fit += fit * folds * select.inner_groups
        total_plan += plan * folds * select.inner_groups
    print(
        f"select floor: learners {total_fit / cores:.0f} s + planning {total_plan / cores:.0f} s"
        f" on {cores} cores ({folds} folds x {select.inner_groups} groups a mode)"
    )


def curve_point_parts(train: TrainParams, select: SelectParams, size: int, cores: int) -> None:
    curve = read(CurveParams, "params.yaml")
    splits, _ = read_splits(MODELS)
    pool = fold_participants(splits, 0, "train")[:size]
    test = fold_participants(splits, 0, "test")
    one = train.model_copy(update={"workers": 1})
    inner = train.model_copy(update={"mc_splits": select.inner_mc_splits, "workers": 1})
    with tempfile.TemporaryDirectory(prefix="hlp-floor-") as tmp:
        t0 = time.process_time()
        train_fold(SEGMENTED, tmp, curve.mode, 2000, pool, one)
        fit = time.process_time() - t0
        inner_fit = inner_plan = 0.0
        groups = S.inner_groups(pool, select.inner_groups, select.seed, 2000)
        for _, held, rest in S.held_out(groups):
            with tempfile.TemporaryDirectory(prefix="hlp-floor-") as sub:
                t0 = time.process_time()
                train_fold(SEGMENTED, sub, curve.mode, 3000, rest, inner)
                inner_fit += time.process_time() - t0
                models = TrainedModels(Path(sub) / curve.mode / "fold_3000", curve.mode, 3000, held)
                t0 = time.process_time()
                for _ in planned_candidates(INGEST, SEGMENTED, curve.mode, held, models):
                    pass
                inner_plan += time.process_time() - t0
        t0 = time.process_time()
        evaluate_fold(INGEST, SEGMENTED, tmp, curve.mode, 2000, test)
        test_plan = time.process_time() - t0
    print(
        f"curve: a point of {size} participants: learners {fit:.1f} CPU s, the nested"
        f" selector's learners {inner_fit:.1f} and planning {inner_plan:.1f}, the test"
        f" planning {test_plan:.1f} (one selection); {cores} cores share the points"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", nargs="+", default=["train", "select", "curve"])
    ap.add_argument("--size", type=int, default=9, help="the curve point's participants")
    ap.add_argument("--cores", type=int, default=2)
    args = ap.parse_args()
    train, select = read(TrainParams, "params.yaml"), read(SelectParams, "params.yaml")
    if "train" in args.parts:
        train_floor(train, read(SegmentParams, "params.yaml").modes, args.cores)
    if "select" in args.parts:
        select_floor(train, select, args.cores)
    if "curve" in args.parts:
        curve_point_parts(train, select, args.size, args.cores)


if __name__ == "__main__":
    main()
