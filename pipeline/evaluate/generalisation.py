"""The general mode on every block: every successful trial of a fold's test participants
planned in the generalised model (`evaluate.planning`, one planner for every mode) and scored
against the person beside the baselines, scored the same way.

Per trial and method: s_HLP = 1/(2N) sum_n D_n (D_n + E_n) over the N found rows (D_n the
same decision, E_n the same element too), I(D), I(E), exact-set agreement and the Jaccard
index of the obstacles moved.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import timings as timings_file
from pipeline.atomic import atomic_file
from pipeline.dataset import BLOCK_NAMES
from pipeline.plan.harness import METHODS
from pipeline.provenance import footer, stamped

MODE = "general"


METRICS = ("s_hlp", "i_d", "i_e", "exact", "jaccard")
NAMES = {
    "hlp": "HLP, least collision (paper)",
    "hlp_learned": "HLP, learned selection",
    "line": "straight-line rule",
    "majority": "majority of training participants (seen scenes)",
    "random": "random valid plan",
    "hlp_oracle": "the best of the paper's candidates for the person (not a planner)",
    "hlp_oracle_options": "the best of the learned selection's options (not a planner)",
}


def method_entry(m: pd.DataFrame) -> dict:
    """Counts, each metric's mean over trials and [mean, std] over folds, and how the plans
    move obstacles, of one method's trials."""
    per_fold = m.groupby("fold")[list(METRICS)].mean()
    return {
        "planned": len(m),
        **{k: float(m[k].mean()) for k in METRICS},
        **{
            f"{k}_folds": [float(per_fold[k].mean()), float(per_fold[k].std(ddof=1))]
            if len(per_fold) > 1
            else None
            for k in METRICS
        },
        "object_row_share": _object_share(m["plan"]),
        "moved_mean": float(m["moved_plan"].mean()),
    }


def report(df, demos, test: list[list[str]]) -> dict:
    """Per block and method over each fold's test participants (a trial counts once per fold
    it is tested in): trials, planned, refused by reason, OOD counts, and each metric as the
    mean over trials and [mean, std] over folds."""
    tested = pd.concat(
        [demos[demos["participant"].isin(people)].assign(fold=k) for k, people in enumerate(test)]
    )
    out = {"folds": len(test), "blocks": {}}
    for block in BLOCK_NAMES:
        mine = tested[tested["block"] == block]
        part = df[df["block"] == block]
        if not len(mine):
            continue
        refused = mine.loc[mine["status"] != "segmented", "reason_code"].value_counts()
        entry = {
            "trials": len(mine),
            "segmented": int((mine["status"] == "segmented").sum()),
            "refused_by_reason": {k: int(v) for k, v in refused.items()},
            "participants": int(mine["participant"].nunique()),
            "methods": {
                method: method_entry(part[part["method"] == method])
                for method in METHODS
                if (part["method"] == method).any()
            },
        }
        h = part[part["method"] == "hlp"]
        entry["human"] = {
            "object_row_share": _object_share(h["human"]),
            "moved_mean": float(h["moved_human"].mean()) if len(h) else None,
        }
        entry["methods"]["hlp"] |= {
            "ood_trials": int((h["ood_rows"] > 0).sum()),
            "ood_rows": int(h["ood_rows"].sum()),
            "rows": int(h["rows"].sum()),
            "zero_row_trials": int((h["rows"] == 0).sum()),
        }
        out["blocks"][block] = entry
    out["standing"] = standing(out["blocks"])
    return out


def _object_share(paths: pd.Series) -> float | None:
    """The share of rows decided "object" in `paths` (the " > "-joined element labels)."""
    labels = [e for path in paths for e in path.split(" > ") if path]
    return sum(not e.startswith("gap ") for e in labels) / len(labels) if labels else None


CEILINGS = {  # where a human ceiling can be measured: several people on one layout
    "practice": None,
    "structured": "on its 30 shared scenes only (reports/scene_heldout.md, Table I's majority)",
    "unstructured": None,
}


def standing(blocks: dict) -> dict:
    """Per block where the general mode stands: the learned selection (HLP's rule where
    there is none) against the straight-line rule, in s_HLP and in exact moved-set
    agreement, and whether a human ceiling exists there (each practice and unstructured
    layout, and every structured layout but the 30 shared scenes, was done by one person)."""
    out = {}
    for block, entry in blocks.items():
        m = entry["methods"]
        best = "hlp_learned" if "hlp_learned" in m else "hlp"
        h = m[best]
        out[block] = {
            "method": best,
            "planned_share": h["planned"] / entry["trials"] if entry["trials"] else None,
            "s_hlp_minus_line": h["s_hlp"] - m["line"]["s_hlp"],
            "exact_minus_line": h["exact"] - m["line"]["exact"],
            "ceiling": CEILINGS.get(block),
        }
    return out


def write(report: dict, df, reports_dir: Path) -> None:
    """generalisation.json/.md, its compact metrics and its plot."""
    reports_dir.mkdir(parents=True, exist_ok=True)
    with atomic_file(reports_dir / "generalisation.json") as tmp:
        tmp.write_text(json.dumps(stamped(report), indent=2, allow_nan=False) + "\n")
    selection = {"hlp_learned": "learned_selection", "hlp": "paper_rule"}
    headline = {  # `dvc metrics show`: the general mode's selection, s_HLP per block
        f"general_mode.{block}_block.s_hlp_{selection[m]}": round(entry["methods"][m]["s_hlp"], 3)
        for block, entry in report["blocks"].items()
        for m in ["hlp_learned" if "hlp_learned" in entry["methods"] else "hlp"]
    }
    with atomic_file(reports_dir / "generalisation_metrics.json") as tmp:
        tmp.write_text(json.dumps(headline, indent=1) + "\n")
    with atomic_file(reports_dir / "generalisation.md") as tmp:
        tmp.write_text(markdown(report) + footer())
    _plot(report, reports_dir / "generalisation.png")
    hlp = df[df["method"] == "hlp"]
    timings_file.write(  # not a tracked report: a rerun must not change those
        reports_dir,
        "generalisation",
        {
            "plan_ms_median": {
                block: float(g["plan_seconds"].median() * 1e3) for block, g in hlp.groupby("block")
            }
        },
    )


def _plot(report: dict, path: Path) -> None:
    """Three panels of bars (mean over test trials) with 95% intervals over folds (the mean
    over folds ± 1.96 std / sqrt(folds), as baselines.png); the legend below the panels."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib.pyplot as plt

    blocks = list(report["blocks"])
    folds = report["folds"]
    methods = [m for m in METHODS if any(m in e["methods"] for e in report["blocks"].values())]
    width = 0.8 / len(methods)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.8), sharey=True)
    panels = {"s_hlp": "s_HLP", "exact": "exact moved set", "jaccard": "Jaccard of moved"}
    for ax, (key, title) in zip(axes, panels.items(), strict=True):
        for j, method in enumerate(methods):
            entries = [report["blocks"][b]["methods"].get(method) for b in blocks]
            values = [e[key] if e else np.nan for e in entries]
            spread = [(e[f"{key}_folds"] or [0, 0])[1] if e else 0 for e in entries]
            errors = [1.96 * sd / np.sqrt(folds) for sd in spread]
            x = np.arange(len(blocks)) + (j - (len(methods) - 1) / 2) * width
            ax.bar(x, values, width, yerr=errors, capsize=2, label=NAMES[method])
        ax.set_xticks(np.arange(len(blocks)), blocks)
        ax.set_ylim(0, 1)
        ax.set_title(title)
    axes[0].set_ylabel(f"mean over test trials (95% interval over {folds} folds)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.suptitle("The general mode on every block, against the person (unseen participants)")
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


def _methods(report: dict) -> list[str]:
    """Every method of every block, and the out-of-distribution rows."""
    lines = [
        "# Beyond the two-row lab: every block in the generalised model",
        "",
        "Generated by `hlp evaluate` (mode `general`): every successful trial of each fold's "
        "test participants, planned in the generalised model (rows found from the objects) and "
        "scored against the person. Means over test trials (mean ± std over folds in brackets). "
        "Every method is scored the same way, row for row: "
        + "; ".join(f"`{k}`: {v}" for k, v in NAMES.items())
        + ". The majority is scored only on the scenes the fold's training participants did.",
        "",
        "| block | method | trials | planned | s_HLP | I(D) | I(E) | exact moved set | Jaccard |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for block, entry in report["blocks"].items():
        for method, r in entry["methods"].items():
            cells = []
            for k in METRICS:
                v, f = r[k], r[f"{k}_folds"]
                cells.append(f"{v:.3f}" + (f" ({f[0]:.3f} ± {f[1]:.3f})" if f else ""))
            lines.append(
                f"| {block} | {method} | {entry['trials']} | {r['planned']} | "
                + " | ".join(cells)
                + " |"
            )
    lines += [
        "",
        "Out of distribution (HLP): rows whose every score was the far-from-data constant",
        "",
    ]
    for block, entry in report["blocks"].items():
        h = entry["methods"]["hlp"]
        lines.append(
            f"- {block}: {h['ood_trials']} of {h['planned']} plans with such a row; "
            f"{h['ood_rows']} of {h['rows']} rows; refused: {entry['refused_by_reason'] or 'none'};"
            f" plans without rows: {h['zero_row_trials']}"
        )
    return lines


def _standing(report: dict) -> list[str]:
    lines: list[str] = []
    lines += [
        "",
        "## Where each block stands",
        "",
        "The learned selection (HLP's rule where there is none) against the straight-line "
        "rule, the trivial rule of every block. A human ceiling exists only where several "
        "people did the same layout: in this dataset the structured block's 30 shared scenes. "
        "Every practice and unstructured layout, and every other structured layout, was done "
        "by one person, so there no ceiling can be measured.",
        "",
        "| block | planned | s_HLP - line | exact moved set - line | human ceiling |",
        "|---|---|---|---|---|",
    ]
    for block, t in report["standing"].items():
        ceiling = t["ceiling"] or "none: each layout done by one person"
        lines.append(
            f"| {block} | {t['planned_share']:.3f} | {t['s_hlp_minus_line']:+.3f} | "
            f"{t['exact_minus_line']:+.3f} | {ceiling} |"
        )
    return lines


def _lost(report: dict) -> list[str]:
    lines: list[str] = []
    lines += [
        "",
        "## Where the agreement is lost",
        "",
        "How often each method decides to move an obstacle in a row, against the people, and",
        "how many obstacles it moves per trial; the selection gap is the oracle of the",
        "selection's options minus the selection's s_HLP: what choosing among its own options",
        "like the person would add.",
        "",
    ]
    shown = [m for m in ("hlp", "hlp_learned", "line", "random") if m in METHODS]
    lines += [
        "| block | rows decided object: people | "
        + " | ".join(shown)
        + " | obstacles moved per trial: people | "
        + " | ".join(shown)
        + " | selection gap (s_HLP) |",
        "|---|" + "---|" * (2 * len(shown) + 3),
    ]
    for block, entry in report["blocks"].items():
        m, people = entry["methods"], entry["human"]

        def cell(method, key, m=m):
            return f"{m[method][key]:.2f}" if method in m else "–"

        best = m.get("hlp_learned", m["hlp"])
        gap = m.get("hlp_oracle_options", m["hlp_oracle"])["s_hlp"] - best["s_hlp"]
        lines.append(
            f"| {block} | {people['object_row_share']:.2f} | "
            + " | ".join(cell(k, "object_row_share") for k in shown)
            + f" | {people['moved_mean']:.2f} | "
            + " | ".join(cell(k, "moved_mean") for k in shown)
            + f" | {gap:.3f} |"
        )
    return lines


def markdown(report: dict) -> str:
    """reports/generalisation.md: every method of every block, where each block stands, and
    where the agreement is lost."""
    return "\n".join([*_methods(report), *_standing(report), *_lost(report)]) + "\n"
