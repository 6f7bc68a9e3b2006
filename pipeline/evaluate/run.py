"""The evaluate stage: plan the held-out participants' demos, score them, regenerate Table I
and the generalisation report.

Outputs:
    <out>/trials.parquet                per-trial decisions, D_n, E_n, s_HLP, accuracies, timing
    <reports>/table1.json, table1.md    Table I, the two-row modes, the paper's values beside them
    <reports>/generalisation.json/.md/.png  the general mode on every block, with baselines
    <reports>/s_hlp_by_participant.csv/.png   mean s_HLP per held-out participant and mode
    <reports>/confusion_<mode>.csv/.png       human vs planned decision per row (DVC plot)
    <reports>/s_hlp_vs_object_rate.csv/.png   per held-out participant: how often they moved
                                              an obstacle in a row, and their s_HLP (DVC plot)
"""

from __future__ import annotations

import itertools
import json
import os
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import ingested, parallel, schemas, tables
from pipeline import timings as timings_file
from pipeline.atomic import atomic_dir, atomic_file, claims
from pipeline.core import metric
from pipeline.core.modes import quirks
from pipeline.evaluate import baselines, calibration, generalisation
from pipeline.inputs import selected_modes
from pipeline.params import EvaluateParams, SegmentParams, overrides, read
from pipeline.plan import heldout as heldout_report
from pipeline.plan.harness import METHODS, evaluate_fold
from pipeline.provenance import footer, stamped
from pipeline.splits import fold_participants, read_splits

PAPER = {  # Table I of the paper: mean, std over 5 folds
    "cg_accuracy": (0.95, 0.002),
    "co_accuracy": (0.85, 0.005),
    "s_hlp": (0.70, 0.011),
    "i_d": (0.79, 0.016),
    "i_e": (0.67, 0.012),
}
HOW = {
    "cg_accuracy": "mean over every gap of every test trial of (raw Cg output == human gap flag,"
    " zeroed in object rows); [1 1] trials included (Q8)",
    "co_accuracy": "mean over every obstacle of every test trial of (raw Co output == moved)",
    "s_hlp": "mean over test trials of 1/4 sum_n D_n (D_n + E_n)",
    "i_d": "(mean D_1 + mean D_2) / 2: the planned row decision (gap/object) is the human's",
    "i_e": "(mean E_1 + mean E_2) / 2: reference: raw classifier outputs of the row equal the"
    " ground truth (Q32); corrected: the planned element is the human's",
}


def aggregate(df: pd.DataFrame) -> dict:
    """Table I metrics over a set of per-trial results (None where a ratio has no cases)."""
    others = df["interaction"] != "[1 1]"
    return {
        "cg_accuracy": _ratio(df["gap_correct"].sum(), df["gaps"].sum()),
        "co_accuracy": _ratio(df["object_correct"].sum(), df["objects"].sum()),
        "s_hlp": float(df["s_hlp"].mean()),
        "i_d": float((df["d1"].mean() + df["d2"].mean()) / 2),
        "i_e": float((df["e1"].mean() + df["e2"].mean()) / 2),
        "cg_accuracy_without_both_object_rows": _ratio(
            df.loc[others, "gap_correct"].sum(), df.loc[others, "gaps"].sum()
        ),
        "trials": len(df),
        "config_rmse_sh": _rmse(df, "sh"),
        "config_rmse_el": _rmse(df, "el"),
    }


def _ratio(num, den) -> float | None:
    return float(num / den) if den else None


def _rmse(df, angle) -> float | None:
    n = df["config_count"].sum()
    return float(np.sqrt(df[f"config_sq_error_{angle}"].sum() / n)) if n else None


def fold_parts(df: pd.DataFrame, mode: str, folds: int) -> list[pd.DataFrame]:
    """Each fold's trials; in reference mode pooled over folds 0..k as the authors' code
    does (Q29)."""
    pooled = not quirks(mode).paper_metric
    return [df[df["fold"] <= k] if pooled else df[df["fold"] == k] for k in range(folds)]


def fold_metrics(df: pd.DataFrame, mode: str, folds: int) -> list[dict]:
    """Table I's metrics per fold (`fold_parts`)."""
    return [aggregate(part) for part in fold_parts(df, mode, folds)]


def over_folds(per_fold: list[dict], keys=tuple(PAPER)) -> dict:
    """Mean and std (ddof 1) over the folds of each metric in `keys`."""
    return {
        k: {
            "mean": float(np.mean([f[k] for f in per_fold])),
            "std": float(np.std([f[k] for f in per_fold], ddof=1)) if len(per_fold) > 1 else 0.0,
        }
        for k in keys
    }


def shared_scene(df: pd.DataFrame, trials: pd.DataFrame) -> np.ndarray:
    """(len(df),) bool: the trial is one of the scenes every participant saw (shared_trial)."""
    flags = trials[["participant", "trial", "shared_trial"]]
    merged = df[["participant", "trial"]].merge(flags, on=["participant", "trial"], how="left")
    return merged["shared_trial"].fillna(False).to_numpy(bool)


def by_scene_kind(df: pd.DataFrame, trials: pd.DataFrame, mode: str, folds: int) -> dict:
    """Table I's metrics on the shared scenes (seen by every participant, so a training
    participant may have done the same scene) and on the others, each over the folds that
    have such test trials."""
    shared = shared_scene(df, trials)
    out = {}
    for kind, mask in (("shared", shared), ("not_shared", ~shared)):
        part = df[mask]
        per_fold = [
            aggregate(p)
            for p in fold_parts(part, mode, folds)
            if p["gaps"].sum() and p["objects"].sum()
        ]
        out[kind] = {"trials": int(mask.sum()), **(over_folds(per_fold) if per_fold else {})}
    return out


def participant_style(df: pd.DataFrame) -> pd.DataFrame:
    """Per held-out participant and mode: the share of rows where the person moved an
    obstacle (`object_rate`), the planner's share, and the mean s_HLP."""
    rows = df.assign(
        human_objects=(df["human_row1"] == "object").astype(int)
        + (df["human_row2"] == "object").astype(int),
        plan_objects=(df["plan_row1"] == "object").astype(int)
        + (df["plan_row2"] == "object").astype(int),
    )
    g = rows.groupby(["mode", "participant"])
    return pd.DataFrame(
        {
            "object_rate": g["human_objects"].sum() / (2 * g.size()),
            "plan_object_rate": g["plan_objects"].sum() / (2 * g.size()),
            "s_hlp": g["s_hlp"].mean(),
            "trials": g.size(),
        }
    ).reset_index()


def human_ceiling(demos: pd.DataFrame, trials: pd.DataFrame) -> dict:
    """Agreement between participants on the 30 shared scenes (paper's element definition).

    Pairwise: every ordered pair of participants who did the same shared scene, one's
    choices as the 'plan' for the other. Majority: each participant against the most common
    decision per row of the others, and the most common element among those who made it.
    """
    shared = trials[trials["shared_trial"] == True][["participant", "trial", "trial_name"]]  # noqa: E712
    d = demos[demos["status"] == "segmented"].merge(shared, on=["participant", "trial"])
    choices = defaultdict(dict)
    for r in d.itertuples():
        choices[r.trial_name][r.participant] = tuple(
            (
                getattr(r, f"row{k}_kind"),
                getattr(r, f"row{k}_gap")
                if getattr(r, f"row{k}_kind") == "gap"
                else getattr(r, f"row{k}_object"),
            )
            for k in (1, 2)
        )
    pair_scores, vote_scores = [], []
    for people in choices.values():
        for a, b in itertools.permutations(people, 2):
            pair_scores.append(metric.agreement(people[a], people[b]))
        for a in people:
            others = [c for p, c in people.items() if p != a]
            if not others:
                continue
            vote = []
            for k in (0, 1):
                kind = Counter(c[k][0] for c in others).most_common(1)[0][0]
                element = Counter(c[k][1] for c in others if c[k][0] == kind).most_common(1)[0][0]
                vote.append((kind, element))
            vote_scores.append(metric.agreement(people[a], tuple(vote)))
    return {
        "scenes": len(choices),
        "pairs": len(pair_scores),
        "pairwise_s_hlp": float(np.mean(pair_scores)) if pair_scores else None,
        "majority_vote_s_hlp": float(np.mean(vote_scores)) if vote_scores else None,
    }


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
    rows: list[dict] = []
    cands: dict[str, list[dict]] = {}  # the calibration's, per two-row mode with selectors
    for job, (fold_rows, fold_cands) in parallel.run_tasks(
        _evaluate_fold, jobs, workers=params.workers, desc="evaluate", unit="fold", quiet=quiet
    ):
        rows += fold_rows
        if fold_cands:
            cands.setdefault(job[3], []).extend(fold_cands)
    table = schemas.conform(
        pa.Table.from_pylist(rows, schemas.EVAL_TRIALS).sort_by(
            [
                ("mode", "ascending"),
                ("fold", "ascending"),
                ("participant", "ascending"),
                ("trial", "ascending"),
                ("method", "ascending"),
            ]
        ),
        schemas.EVAL_TRIALS,
        "evaluated trials",
    )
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
        pq.write_table(table, tmp / "trials.parquet")
    reports_dir = Path(reports_dir)
    if table_modes:
        write_reports(report, paper_rule, table_modes, reports_dir)
    if general:
        generalisation.write(report["generalisation"], df[df["mode"] == "general"], reports_dir)
    baselines.write(df, trials, report, reports_dir)
    for mode, (rep, rows) in calibrated.items():  # the two-row modes with selectors
        _write_calibration(rep, rows, reports_dir, mode)
    return report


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


def learned_report(mine: pd.DataFrame, trials: pd.DataFrame, mode: str, folds: int) -> dict:
    """Table I's metrics of every selection and baseline of a two-row mode (the same
    test trials), by scene kind too, and how often the learned selection chose another path
    than the least-collision rule."""
    keys = ["fold", "participant", "trial"]
    rule, learned = mine[mine["method"] == "hlp"], mine[mine["method"] == "hlp_learned"]
    both = learned.merge(rule[[*keys, "plan"]], on=keys, suffixes=("", "_rule"))
    methods = {}
    for method in METHODS:
        part = mine[mine["method"] == method]
        if not len(part):
            continue
        shared = shared_scene(part, trials)
        methods[method] = {
            "trials": len(part),
            **over_folds(
                [metric_folds(p) for p in fold_parts(part, mode, folds) if len(p)],
                ("s_hlp", "i_d", "i_e", "exact"),
            ),
            "by_scene_kind": {
                kind: {
                    "trials": int(mask.sum()),
                    **(
                        over_folds(
                            [
                                metric_folds(p)
                                for p in fold_parts(part[mask], mode, folds)
                                if len(p)
                            ],
                            ("s_hlp", "i_d", "i_e", "exact"),
                        )
                        if mask.any()
                        else {}
                    ),
                }
                for kind, mask in (("shared", shared), ("not_shared", ~shared))
            },
        }
    return {
        "learned_selection": over_folds(fold_metrics(learned, mode, folds)),
        "learned_selection_by_scene_kind": by_scene_kind(learned, trials, mode, folds),
        "learned_selection_changed_share": float((both["plan"] != both["plan_rule"]).mean()),
        "methods": methods,
    }


def metric_folds(part: pd.DataFrame) -> dict:
    """The paper-definition metrics of one fold's trials of one method."""
    return {
        "s_hlp": float(part["s_hlp"].mean()),
        "i_d": float(part["i_d"].mean()),
        "i_e": float(part["i_e"].mean()),
        "exact": float(part["exact"].mean()),
    }


def table1_report(df: pd.DataFrame, trials: pd.DataFrame, seg_dir, modes, folds: int) -> dict:
    """Table I per mode (mean and std over the folds, every fold), the paper's values, how
    each number is computed and the human ceiling."""
    ref_demos = tables.read(Path(seg_dir) / modes[0] / "demos.parquet", schemas.DEMOS).to_pandas()
    report = {
        "folds": folds,
        "modes": {},
        "paper": {k: {"mean": m, "std": s} for k, (m, s) in PAPER.items()},
        "how": HOW,
        "human_ceiling": human_ceiling(ref_demos, trials),
    }
    for mode in modes:
        mine = df[df["mode"] == mode]
        per_fold = fold_metrics(mine, mode, folds)
        style = participant_style(mine)
        report["modes"][mode] = {
            "table1": over_folds(per_fold),
            "per_fold": per_fold,
            "pooling": "cumulative over folds 0..k (Q29)"
            if not quirks(mode).paper_metric
            else "per fold",
            "all_test_trials": aggregate(mine),
            "by_scene_kind": by_scene_kind(mine, trials, mode, folds),
            "participants": {
                "object_rate_range": [
                    float(style["object_rate"].min()),
                    float(style["object_rate"].max()),
                ],
                "s_hlp_object_rate_correlation": float(style["s_hlp"].corr(style["object_rate"]))
                if len(style) > 2
                else None,
            },
        }
    return report


def write_reports(report: dict, df: pd.DataFrame, modes, reports_dir: Path) -> None:
    """table1.json/.md, the compact metrics, the plot data and plots, the timings."""
    reports_dir.mkdir(parents=True, exist_ok=True)
    per_p = df.groupby(["participant", "mode"])["s_hlp"].mean().unstack()
    with atomic_file(reports_dir / "s_hlp_by_participant.csv") as tmp:
        per_p.to_csv(tmp)
    with atomic_file(reports_dir / "s_hlp_vs_object_rate.csv") as tmp:
        participant_style(df).round(6).to_csv(tmp, index=False)
    for mode in modes:
        part = df[df["mode"] == mode]
        conf = pd.DataFrame(
            {
                "actual": np.concatenate([part["human_row1"], part["human_row2"]]),
                "predicted": np.concatenate([part["plan_row1"], part["plan_row2"]]),
            }
        )
        with atomic_file(reports_dir / f"confusion_{mode}.csv") as tmp:
            conf.to_csv(tmp, index=False)
    with atomic_file(reports_dir / "table1.json") as tmp:
        tmp.write_text(json.dumps(stamped(report), indent=2, allow_nan=False) + "\n")
    headline = {  # `dvc metrics show`: s_HLP per mode (the rest in table1.json)
        m: {"s_hlp": round(r["table1"]["s_hlp"]["mean"], 4)}
        | ({"learned": round(r["learned_selection"]["s_hlp"]["mean"], 4)}
           if "learned_selection" in r else {})
        for m, r in report["modes"].items()
    }  # fmt: skip
    with atomic_file(reports_dir / "table1_metrics.json") as tmp:  # `dvc metrics show`
        tmp.write_text(json.dumps(headline, indent=1) + "\n")
    timings = {
        "plan_ms_median": {
            m: float(g["plan_seconds"].median() * 1e3) for m, g in df.groupby("mode")
        }
    }
    timings_file.write(reports_dir, "evaluate", timings)
    with atomic_file(reports_dir / "table1.md") as tmp:
        tmp.write_text(table1_markdown(report) + footer())
    _plots(df, modes, reports_dir)


def table1_markdown(report: dict) -> str:
    names = {
        "cg_accuracy": "Cg accuracy",
        "co_accuracy": "Co accuracy",
        "s_hlp": "s_HLP",
        "i_d": "s_HLP: I(D_n)",
        "i_e": "s_HLP: I(E_n)",
    }
    modes = list(report["modes"])
    lines = [
        "# Table I: HLP against the held-out participants",
        "",
        f"{report['folds']} folds; mean ± std over folds. Generated by `hlp evaluate`.",
        "",
        "| metric | paper | " + " | ".join(modes) + " | how it is computed |",
        "|---|---|" + "---|" * len(modes) + "---|",
    ]
    for key, name in names.items():
        paper = report["paper"][key]
        cells = [
            f"{report['modes'][m]['table1'][key]['mean']:.3f} ± "
            f"{report['modes'][m]['table1'][key]['std']:.3f}"
            for m in modes
        ]
        lines.append(
            f"| {name} | {paper['mean']:.2f} ± {paper['std']:.3f} | "
            + " | ".join(cells)
            + f" | {report['how'][key]} |"
        )
    lines += [
        "",
        "Per fold (reference: pooled over folds 0..k, Q29; corrected: each fold alone):",
        "",
        "| mode | fold | trials | Cg | Co | s_HLP | I(D_n) | I(E_n) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for m in modes:
        for k, f in enumerate(report["modes"][m]["per_fold"]):
            lines.append(
                f"| {m} | {k} | {f['trials']} | {f['cg_accuracy']:.3f} | "
                f"{f['co_accuracy']:.3f} | {f['s_hlp']:.3f} | {f['i_d']:.3f} | "
                f"{f['i_e']:.3f} |"
            )
    kinds = {"shared": "shared scenes", "not_shared": "other scenes"}
    lines += [
        "",
        "## By scene kind",
        "",
        "The 30 shared scenes were done by every participant, so a test participant's shared "
        "scene was also in the training participants' data; the other scenes were not shared "
        "across participants. Mean ± std over folds.",
        "",
        "| mode | scenes | test trials | Cg | Co | s_HLP | I(D_n) | I(E_n) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for m in modes:
        for kind, r in report["modes"][m]["by_scene_kind"].items():
            cells = [f"{r[k]['mean']:.3f} ± {r[k]['std']:.3f}" if k in r else "–" for k in names]
            lines.append(f"| {m} | {kinds[kind]} | {r['trials']} | " + " | ".join(cells) + " |")
    learned = [m for m in modes if "methods" in report["modes"][m]]
    if learned:
        lines += [
            "",
            "## Selection against the strong baselines",
            "",
            "The same test trials, every method scored the same way (the paper's element "
            "definition): "
            + "; ".join(f"`{k}`: {v}" for k, v in generalisation.NAMES.items())
            + ". The learned selector (`hlp select`) was trained on candidates that learners "
            "trained without each inner group of the fold's training participants planned for "
            "that group. The majority is scored only on scenes the fold's training participants "
            "also did (the shared ones). Mean ± std over folds.",
            "",
            "| mode | method | s_HLP | I(D_n) | I(E_n) | exact moved set | s_HLP shared scenes | "
            "s_HLP other scenes |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for m in learned:
            for method, r in report["modes"][m]["methods"].items():
                cells = [f"{r[k]['mean']:.3f} ± {r[k]['std']:.3f}" for k in ("s_hlp", "i_d", "i_e")]
                cells.append(f"{r['exact']['mean']:.3f}")
                cells += [
                    f"{r['by_scene_kind'][k]['s_hlp']['mean']:.3f}"
                    if "s_hlp" in r["by_scene_kind"][k]
                    else "–"
                    for k in ("shared", "not_shared")
                ]
                lines.append(f"| {m} | {method} | " + " | ".join(cells) + " |")
            changed = report["modes"][m]["learned_selection_changed_share"]
            lines += ["", f"The learned selection changes {changed:.1%} of the paper rule's plans."]
        c = report["human_ceiling"]
        lines += [
            "",
            f"Reference: two participants on the same scene agree at s_HLP "
            f"{c['pairwise_s_hlp']:.3f} (mean pairwise, shared scenes); a majority of the others "
            f"at {c['majority_vote_s_hlp']:.3f}.",
        ]
    lines += [
        "",
        "## Participant style",
        "",
        "Per held-out participant, the share of rows in which they moved an obstacle against "
        "their mean s_HLP (`s_hlp_vs_object_rate.csv`, `.png`).",
        "",
    ]
    for m in modes:
        st = report["modes"][m]["participants"]
        lo, hi = st["object_rate_range"]
        corr = st["s_hlp_object_rate_correlation"]
        lines.append(
            f"- {m}: object rate {lo:.2f} to {hi:.2f}; correlation of s_HLP with it "
            + ("–" if corr is None else f"{corr:+.2f}")
        )
    c = report["human_ceiling"]
    lines += [
        "",
        "## Human ceiling (shared scenes, paper's element definition)",
        "",
        f"- scenes: {c['scenes']}, ordered participant pairs: {c['pairs']}",
        f"- mean pairwise s_HLP between participants: {c['pairwise_s_hlp']:.3f}",
        f"- leave-one-participant-out majority vote: {c['majority_vote_s_hlp']:.3f}",
    ]
    for m in modes:
        a = report["modes"][m]["all_test_trials"]
        lines.append(
            f"- HLP ({m}, all test trials, this mode's E_n): s_HLP {a['s_hlp']:.3f}; "
            f"Cg accuracy without [1 1] trials {a['cg_accuracy_without_both_object_rows']:.3f}"
        )
    if "scene_heldout" in report:
        lines += ["", *heldout_report.section(report["scene_heldout"])]
    return "\n".join(lines) + "\n"


def _plots(df: pd.DataFrame, modes, reports_dir: Path) -> None:
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib.pyplot as plt

    per_p = df.groupby(["participant", "mode"])["s_hlp"].mean().unstack()
    ax = per_p.plot.bar(figsize=(10, 4), ylim=(0, 1), ylabel="mean s_HLP", rot=90)
    ax.set_title("s_HLP per held-out participant")
    plt.tight_layout()
    plt.savefig(reports_dir / "s_hlp_by_participant.png", dpi=100)
    plt.close()
    style = participant_style(df)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for mode, g in style.groupby("mode"):
        ax.scatter(g["object_rate"], g["s_hlp"], label=f"{mode}: s_HLP", alpha=0.8)
    ax.set_xlabel("share of rows in which the participant moved an obstacle")
    ax.set_ylabel("mean s_HLP over their test trials")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_title("s_HLP against participant style")
    ax.legend(loc="lower left")
    plt.tight_layout()
    with atomic_file(reports_dir / "s_hlp_vs_object_rate.png") as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    for mode in modes:
        part = df[df["mode"] == mode]
        actual = np.concatenate([part["human_row1"], part["human_row2"]])
        pred = np.concatenate([part["plan_row1"], part["plan_row2"]])
        kinds = ["gap", "object"]
        m = np.array([[np.sum((actual == a) & (pred == p)) for p in kinds] for a in kinds])
        fig, ax = plt.subplots(figsize=(4, 4))
        ax.imshow(m, cmap="Blues")
        for i in range(2):
            for j in range(2):
                ax.text(j, i, str(m[i, j]), ha="center", va="center")
        ax.set_xticks([0, 1], kinds)
        ax.set_yticks([0, 1], kinds)
        ax.set_xlabel("planned")
        ax.set_ylabel("human")
        ax.set_title(f"row decisions ({mode})")
        plt.tight_layout()
        plt.savefig(reports_dir / f"confusion_{mode}.png", dpi=100)
        plt.close(fig)


def main(args) -> int:
    """`hlp` evaluate: its options are declared in `pipeline/stages.py`."""
    modes = read(SegmentParams, args.params).modes
    params = read(EvaluateParams, args.params, overrides(args, "workers"))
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

        save_recording(
            args.rrd, args.ingest, args.segmented, args.models, modes[0], params.rerun_trials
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
