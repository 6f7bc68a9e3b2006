"""The select stage: a learned path selector per (mode, fold) (`pipeline/learning/selector.py`).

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
import sys
import time
from pathlib import Path

from pipeline import parallel, store
from pipeline.atomic import atomic_dir, claims
from pipeline.core.modes import quirks
from pipeline.errors import SourceError
from pipeline.learning import selector as S
from pipeline.paramfile import overrides, read
from pipeline.params import SelectParams, TrainParams
from pipeline.plan.candidates import group_candidates, write_candidates
from pipeline.provenance import stamped
from pipeline.splits import fold_participants, read_splits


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


def fit_selector(folder: str, mode: str, fold: int, groups, params: SelectParams) -> dict:
    """Choose, fit and save one fold's selector from its training rows; its card."""
    return S.save(Path(folder), mode, fold, groups, params)


def main(args) -> int:
    """`hlp` select: its options are declared in `pipeline/stages.py`."""
    params = read(SelectParams, args.params, overrides(args, "workers"))
    train = read(TrainParams, args.params)
    store.check_trained_with(args.models, train)  # the models are of these settings
    t0 = time.perf_counter()
    report = run(params, train, args.ingest, args.segmented, args.models, args.out, args.quiet)
    for mode, folds in report["modes"].items():
        for fold, v in folds.items():
            print(
                f"select [{mode} {fold}]: inner-group s_HLP learned {v['s_hlp_chosen']:.3f}, "
                f"least collision {v['s_hlp_least_collision']:.3f}, "
                f"oracle {v['s_hlp_oracle']:.3f} over {v['trials']} trials",
                file=sys.stderr,
            )
    print(f"select: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
