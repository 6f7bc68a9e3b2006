"""The evaluate stage: plan the held-out participants' demos, score them, regenerate Table I
and the generalisation report.

Outputs:
    <out>/trials.parquet                per-trial decisions, D_n, E_n, s_HLP, accuracies, timing
    <reports>/table1.json, table1.md    Table I, the two-row modes, the paper's values beside them
                                        (`table1.py`)
    <reports>/generalisation.json/.md/.png  the general mode on every block, with baselines
    <reports>/s_hlp_by_participant.csv/.png   mean s_HLP per held-out participant and mode
    <reports>/confusion_<mode>.csv/.png       human vs planned decision per row (DVC plot)
    <reports>/s_hlp_vs_object_rate.csv/.png   per held-out participant: how often they moved
                                              an obstacle in a row, and their s_HLP (DVC plot)
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import ingested, parallel, schemas, store, tables
from pipeline.atomic import atomic_dir, atomic_file, claims
from pipeline.core.modes import quirks
from pipeline.evaluate import baselines, calibration, generalisation
from pipeline.evaluate.table1 import learned_report, table1_report, write_reports
from pipeline.inputs import selected_modes
from pipeline.paramfile import overrides, read
from pipeline.params import EvaluateParams, SegmentParams, TrainParams
from pipeline.plan.harness import evaluate_fold
from pipeline.provenance import footer, stamped
from pipeline.splits import fold_participants, read_splits


@claims("evaluate", out="out_dir", inputs=("ingest_dir", "seg_dir", "models_dir"))
def run(
    ingest_dir,
    seg_dir,
    models_dir,
    out_dir,
    reports_dir,
    modes,
    params: EvaluateParams,
    quiet: bool = False,
    selectors_dir=None,
    heldout_json=None,
) -> dict:
    """Evaluate every (mode, fold); write the per-trial table, Table I and plots. With
    `selectors_dir` (the select stage's output), the modes it has selectors for are also
    planned with the learned selection; with `heldout_json` (the heldout stage's report),
    Table I and the baselines carry its section."""
    splits, folds = read_splits(models_dir)
    table_modes = [m for m in modes if not quirks(m).general_layout]
    general = len(table_modes) < len(modes)
    test = [fold_participants(splits, k, "test") for k in range(folds)]
    training = [fold_participants(splits, k, "train") for k in range(folds)]
    dirs = (str(ingest_dir), str(seg_dir), str(models_dir))
    selectors = None if selectors_dir is None else str(selectors_dir)
    selected = set() if selectors is None else selected_modes(selectors)  # select.modes
    jobs = [  # the general mode's (longest) first
        (*dirs, m, k, test[k], selectors if m in selected else None, training[k])
        for m in sorted(modes, key=lambda m: not quirks(m).general_layout)
        for k in range(folds)
    ]
    table, cands = _planned(jobs, params.workers, quiet)
    df = table.to_pandas()
    trials = ingested.trials(ingest_dir).to_pandas()
    report: dict = {}
    calibrated: dict = {}
    if heldout_json is not None:
        report["scene_heldout"] = json.loads(Path(heldout_json).read_text())
    two_row = df[df["mode"].isin(table_modes)]
    paper_rule = two_row[two_row["method"] == "hlp"]
    if table_modes:
        report |= table1_report(paper_rule, trials, seg_dir, table_modes, folds)
        for mode in table_modes:
            mine = two_row[two_row["mode"] == mode]
            if (mine["method"] == "hlp_learned").any():
                report["modes"][mode] |= learned_report(mine, trials, mode, folds)
                calibrated[mode] = _calibration(cands.get(mode, []), mode, params)
    if general:
        demos = tables.read(Path(seg_dir) / "general" / "demos.parquet", schemas.LAYOUT_DEMOS)
        report["generalisation"] = generalisation.report(
            df[df["mode"] == "general"], demos.to_pandas(), test
        )
    with atomic_dir(out_dir, "evaluate") as tmp:
        trials_table = table.drop_columns([schemas.PLAN_SECONDS.name])
        schemas.validate(trials_table, schemas.EVAL_TRIALS, "evaluated trials")
        pq.write_table(trials_table, tmp / "trials.parquet")
    reports_dir = Path(reports_dir)
    if table_modes:
        write_reports(report, paper_rule, table_modes, reports_dir)
    if general:
        generalisation.write(report["generalisation"], df[df["mode"] == "general"], reports_dir)
    baselines.write(df, trials, report, reports_dir)
    for mode, (rep, rows) in calibrated.items():  # the two-row modes with selectors
        _write_calibration(rep, rows, reports_dir, mode)
    return report


def _planned(jobs: list[tuple], workers: int, quiet: bool) -> tuple[pa.Table, dict]:
    """Every fold planned: (the per-trial table, sorted and checked; the calibration's
    candidates per two-row mode with selectors)."""
    rows: list[dict] = []
    cands: dict[str, list[dict]] = {}
    for job, (fold_rows, fold_cands) in parallel.run_tasks(
        _evaluate_fold, jobs, workers=workers, desc="evaluate", unit="fold", quiet=quiet
    ):
        rows += fold_rows
        if fold_cands:
            cands.setdefault(job[3], []).extend(fold_cands)
    order = ["mode", "fold", "participant", "trial", "method"]
    timed = schemas.EVAL_TRIALS.append(schemas.PLAN_SECONDS)  # the time for the reports only
    table = pa.Table.from_pylist(rows, timed).sort_by([(k, "ascending") for k in order])
    return schemas.conform(table, timed, "evaluated trials"), cands


def _evaluate_fold(
    ingest_dir, seg_dir, models_dir, mode, fold, participants, selectors_dir, training
) -> tuple[list[dict], list[dict]]:
    """`evaluate_fold`'s rows, and in a two-row mode with a selector the calibration's
    candidates, read from the same plans of the learned selection."""
    cands: list[dict] = []
    keep = None
    if selectors_dir is not None and not quirks(mode).general_layout:

        def keep(demo, learned, selector):
            cands.extend(calibration.candidate_rows(fold, demo, learned, selector))

    rows = evaluate_fold(
        ingest_dir, seg_dir, models_dir, mode, fold, participants, selectors_dir, training,
        on_learned=keep,
    )  # fmt: skip
    return rows, cands


def _calibration(cands: list[dict], mode: str, params: EvaluateParams):
    """(report, rows) of the calibration to a new person (`calibration.py`)."""
    cands = pd.DataFrame(cands)
    ks, draws = params.calibration_ks, params.calibration_draws
    rows = calibration.curve(cands, ks, draws, params.calibration_seed)
    return calibration.report(cands, rows, mode, ks, draws), rows


def _write_calibration(rep: dict, rows: pd.DataFrame, reports_dir: Path, mode: str) -> None:
    """reports/calibration_<mode>.json/.md, the curve's plot data (.csv) and plot (.png)."""
    reports_dir.mkdir(parents=True, exist_ok=True)
    with atomic_file(reports_dir / f"calibration_{mode}.json") as tmp:
        tmp.write_text(json.dumps(stamped(rep), indent=2, allow_nan=False) + "\n")
    with atomic_file(reports_dir / f"calibration_{mode}.md") as tmp:
        tmp.write_text(calibration.markdown(rep) + footer())
    with atomic_file(reports_dir / f"calibration_{mode}.csv") as tmp:
        curve = rows.groupby("k")["s_hlp"].mean() if len(rows) else pd.Series(name="s_hlp")
        curve.round(6).rename_axis("k").reset_index().to_csv(tmp, index=False)
    with atomic_file(reports_dir / f"calibration_{mode}.png") as tmp:
        calibration.plot(rows, tmp, rep["ks"])


def main(args) -> int:
    """`hlp` evaluate: its options are declared in `pipeline/stages.py`."""
    modes = read(SegmentParams, args.params).modes
    params = read(EvaluateParams, args.params, overrides(args, "workers"))
    store.check_trained_with(args.models, read(TrainParams, args.params))  # Table I of them
    t0 = time.perf_counter()
    report = run(
        args.ingest,
        args.segmented,
        args.models,
        args.out,
        args.reports,
        modes,
        params,
        quiet=args.quiet,
        selectors_dir=args.selectors,
        heldout_json=args.heldout,
    )
    if args.rrd:
        from pipeline.evaluate.view import save_recording

        shown = "corrected" if "corrected" in modes else modes[0]  # the README's lead
        save_recording(
            args.rrd,
            args.ingest,
            args.segmented,
            args.models,
            shown,
            params.rerun_trials,
            args.selectors,
        )
    for mode, r in report.get("modes", {}).items():
        for name, t in (("", r["table1"]), (" learned selection", r.get("learned_selection"))):
            if t:
                print(
                    f"evaluate [{mode}{name}]: "
                    + ", ".join(f"{k} {v['mean']:.3f}±{v['std']:.3f}" for k, v in t.items()),
                    file=sys.stderr,
                )
    for block, entry in report.get("generalisation", {}).get("blocks", {}).items():
        m = entry["methods"]
        print(
            f"evaluate [general {block}]: planned {m['hlp']['planned']}/{entry['trials']}, "
            + ", ".join(
                f"{name} s_HLP {r['s_hlp']:.3f} exact {r['exact']:.3f}"
                for name, r in m.items()
                if r["s_hlp"] is not None
            ),
            file=sys.stderr,
        )
    print(f"evaluate: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
