"""Table I: the paper's five metrics over the folds (mean and std), by scene kind, the
learned selection and the baselines on the same trials, the human ceiling on the shared
scenes, each held-out participant's style; its JSON, Markdown and plots.

Outputs (written by `write_reports`): <reports>/table1.json, table1.md, table1_metrics.json,
s_hlp_by_participant.csv/.png, confusion_<mode>.csv/.png, s_hlp_vs_object_rate.csv/.png.
"""

from __future__ import annotations

import itertools
import json
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import schemas, tables
from pipeline import timings as timings_file
from pipeline.atomic import atomic_file
from pipeline.core import metric
from pipeline.core.modes import quirks
from pipeline.evaluate import table1_md, table1_plots
from pipeline.plan.harness import METHODS
from pipeline.provenance import footer, stamped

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
    per_p = df.groupby(["participant", "mode"])["s_hlp"].mean().round(6).reset_index()
    with atomic_file(reports_dir / "s_hlp_by_participant.csv") as tmp:  # long: a row a mode
        per_p[["participant", "mode", "s_hlp"]].to_csv(tmp, index=False)
    with atomic_file(reports_dir / "s_hlp_vs_object_rate.csv") as tmp:
        participant_style(df).round(6).to_csv(tmp, index=False)
    for mode in modes:
        part = df[df["mode"] == mode]
        conf = pd.DataFrame(
            {
                "person": np.concatenate([part["human_row1"], part["human_row2"]]),
                "plan": np.concatenate([part["plan_row1"], part["plan_row2"]]),
            }
        )
        with atomic_file(reports_dir / f"confusion_{mode}.csv") as tmp:
            conf.to_csv(tmp, index=False)
    with atomic_file(reports_dir / "table1.json") as tmp:
        tmp.write_text(json.dumps(stamped(report), indent=2, allow_nan=False) + "\n")
    headline = {  # `dvc metrics show`: Table I's s_HLP per mode and selection, in words
        f"table1.{m}_mode.s_hlp_{name}": round(r[key]["s_hlp"]["mean"], 4)
        for m, r in report["modes"].items()
        for key, name in (("table1", "paper_rule"), ("learned_selection", "learned_selection"))
        if key in r
    }
    with atomic_file(reports_dir / "table1_metrics.json") as tmp:  # `dvc metrics show`
        tmp.write_text(json.dumps(headline, indent=1) + "\n")
    timings = {
        "plan_ms_median": {
            m: float(g["plan_seconds"].median() * 1e3) for m, g in df.groupby("mode")
        }
    }
    timings_file.write(reports_dir, "evaluate", timings)
    with atomic_file(reports_dir / "table1.md") as tmp:
        tmp.write_text(table1_md.table1_markdown(report) + footer())
    table1_plots.plots(df, modes, reports_dir, participant_style(df))
