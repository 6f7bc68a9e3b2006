"""The general mode on every block: every successful trial of a fold's test participants
planned in the generalised model and scored against the person, beside two baselines
scored the same way: the straight-line rule (per row the obstacle the start-target line
runs into, else the gap it passes through; it moves every obstacle on the line) and a
random valid plan (per row any element, uniformly).

Per trial and method: s_HLP = 1/(2N) sum_n D_n (D_n + E_n) over the N found rows (D_n the
same decision, E_n the same element too), I(D), I(E), exact-set agreement and the Jaccard
index of the obstacles moved.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.compute as pc

from pipeline import schemas, tables
from pipeline import timings as timings_file
from pipeline.atomic import atomic_file
from pipeline.core import arm, metric
from pipeline.core import layout as lay
from pipeline.core import layout_planner as lp
from pipeline.core import layout_segmentation as ls
from pipeline.core.modes import quirks
from pipeline.dataset import BLOCK_NAMES
from pipeline.demos import demo_trials, participant_layout_demos
from pipeline.train.adapter import TrainedModels

MODE = "general"
# hlp_oracle: the best, for this person, of the candidate paths HLP chose among (a
# diagnostic upper bound of its selection, not a planner).
METHODS = ("hlp", "line", "random", "hlp_oracle")


def _label(scene: lay.Layout, kind: str, index: int) -> str:
    return scene.names[index] if kind == "object" else f"gap {index + 1}"


def _score(human: list[tuple], plan: list[tuple], moved_h: set, moved_p: set) -> dict:
    d = [int(h[0] == p[0]) for h, p in zip(human, plan, strict=True)]
    e = [int(dn and h == p) for dn, h, p in zip(d, human, plan, strict=True)]
    union = moved_h | moved_p
    n = max(1, len(d))
    return {
        "s_hlp": metric.s_hlp(d, e) if d else 1.0,
        "i_d": sum(d) / n if d else 1.0,
        "i_e": sum(e) / n if d else 1.0,
        "exact": moved_h == moved_p,
        "jaccard": len(moved_h & moved_p) / len(union) if union else 1.0,
    }


def _moved_by(choices: list[tuple]) -> set[int]:
    return {i for kind, i in choices if kind == "object"}


def random_plan(scene: lay.Layout, rng: np.random.Generator) -> list[tuple]:
    """Per row, any of its gaps and obstacles, uniformly."""
    out = []
    for r in range(scene.rows):
        gaps, obstacles = scene.row_elements(r)
        options = [("gap", int(i)) for i in gaps] + [("object", int(i)) for i in obstacles]
        out.append(options[int(rng.integers(len(options)))])
    return out


def evaluate_general_fold(
    ingest_dir: str,
    seg_dir: str,
    models_dir: str,
    fold: int,
    participants: list[str],
    seed: int = 1,
) -> list[dict]:
    """Per (trial, method) results of the general mode's fold: every segmented demo of the
    fold's test participants, in every block."""
    q = quirks(MODE)
    models = TrainedModels(Path(models_dir) / MODE / f"fold_{fold}", MODE)
    demos = tables.read(Path(seg_dir) / MODE / "demos.parquet", schemas.LAYOUT_DEMOS)
    segmented = demos.filter(pc.equal(demos["status"], "segmented"))
    trials = demo_trials(Path(ingest_dir), BLOCK_NAMES).to_pylist()
    out = []
    for p in participants:
        mine = set(segmented.filter(pc.equal(segmented["participant"], p))["trial"].to_pylist())
        rows = [r for r in trials if r["participant"] == p and r["trial"] in mine]
        for demo in participant_layout_demos(Path(ingest_dir), p, rows, True):
            if demo.inp is not None:
                out += _trial_rows(demo, models, q, fold, seed)
    return out


def _trial_rows(demo, models, q, fold: int, seed: int) -> list[dict]:
    """The HLP plan and both baselines of one demo, each scored against the person."""
    seg = ls.segment(demo.inp)
    scene = demo.inp.scene
    human = list(zip(seg.decisions, seg.elements, strict=True))
    moved_h = set(seg.moved)
    lengths, config, joints = arm.start_state(
        demo.inp.hand[0], demo.inp.shoulder[0], demo.inp.elbow[0], seg.lengths
    )
    t0 = time.perf_counter()
    result = lp.plan_layout(scene, models, lengths, config, joints, q)
    seconds = time.perf_counter() - t0
    line = [lay.line_choice(scene, r) for r in range(scene.rows)]
    rng = np.random.default_rng(
        [seed, fold, int(demo.participant.removeprefix("sub_")), demo.trial]
    )
    rand = random_plan(scene, rng)
    oracle = max(
        ([(e.kind, e.index) for e in path] for path in result.alternatives),
        key=lambda c: _score(human, c, moved_h, _moved_by(c))["s_hlp"],
    )
    plans = {
        "hlp": ([(e.kind, e.index) for e in result.elements], set(result.moved)),
        "hlp_oracle": (oracle, _moved_by(oracle)),
        "line": (line, lay.moved_on_line(scene)),
        "random": (rand, _moved_by(rand)),
    }
    out = []
    for method, (chosen, moved_p) in plans.items():
        score = _score(human, chosen, moved_h, moved_p)
        out.append(
            {
                "participant": demo.participant,
                "trial": demo.trial,
                "mode": MODE,
                "block": demo.block,
                "fold": fold,
                "method": method,
                "rows": scene.rows,
                "human": " > ".join(_label(scene, *h) for h in human),
                "plan": " > ".join(_label(scene, *c) for c in chosen),
                **score,
                "moved_human": len(moved_h),
                "moved_plan": len(moved_p),
                "ood_rows": len(result.ood_rows) if method == "hlp" else None,
                "plan_seconds": seconds if method == "hlp" else None,
            }
        )
    return out


METRICS = ("s_hlp", "i_d", "i_e", "exact", "jaccard")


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
            "methods": {},
        }
        for method in METHODS:
            m = part[part["method"] == method]
            per_fold = m.groupby("fold")[list(METRICS)].mean()
            entry["methods"][method] = {
                "planned": len(m),
                **{k: float(m[k].mean()) if len(m) else None for k in METRICS},
                **{
                    f"{k}_folds": [float(per_fold[k].mean()), float(per_fold[k].std(ddof=1))]
                    if len(per_fold) > 1
                    else None
                    for k in METRICS
                },
            }
        for method in METHODS:
            m = part[part["method"] == method]
            entry["methods"][method] |= {
                "object_row_share": _object_share(m["plan"]),
                "moved_mean": float(m["moved_plan"].mean()) if len(m) else None,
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
    out["targets"] = targets(out["blocks"])
    return out


def _object_share(paths: pd.Series) -> float | None:
    """The share of rows decided "object" in `paths` (the " > "-joined element labels)."""
    labels = [e for path in paths for e in path.split(" > ") if path]
    return sum(not e.startswith("gap ") for e in labels) / len(labels) if labels else None


def targets(blocks: dict) -> dict:
    """Issue 11's targets, measured: planned share >= 0.99 per block, unstructured s_HLP
    within 0.05 of the structured block's, HLP exact-set agreement >= the line rule's + 0.10
    per block."""
    out = {}
    for block, entry in blocks.items():
        h, line = entry["methods"]["hlp"], entry["methods"]["line"]
        share = h["planned"] / entry["trials"]
        out[f"planned_share_{block}"] = {"value": share, "target": ">= 0.99", "met": share >= 0.99}
        if h["exact"] is not None:
            margin = h["exact"] - line["exact"]
            out[f"exact_over_line_{block}"] = {
                "value": margin,
                "target": ">= 0.10",
                "met": margin >= 0.10,
            }
    if all(
        b in blocks and blocks[b]["methods"]["hlp"]["s_hlp"] is not None for b in BLOCK_NAMES[1:]
    ):
        gap = (
            blocks["unstructured"]["methods"]["hlp"]["s_hlp"]
            - blocks["structured"]["methods"]["hlp"]["s_hlp"]
        )
        out["s_hlp_unstructured_minus_structured"] = {
            "value": gap,
            "target": ">= -0.05",
            "met": gap >= -0.05,
        }
    return out


def write(report: dict, df, reports_dir: Path) -> None:
    """generalisation.json/.md, its compact metrics and its plot."""
    reports_dir.mkdir(parents=True, exist_ok=True)
    with atomic_file(reports_dir / "generalisation.json") as tmp:
        tmp.write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
    headline = {
        block: {
            f"{method}_{k}": round(r[k], 4)
            for method, r in entry["methods"].items()
            for k in ("s_hlp", "exact")
            if r[k] is not None
        }
        for block, entry in report["blocks"].items()
    }
    with atomic_file(reports_dir / "generalisation_metrics.json") as tmp:  # `dvc metrics show`
        tmp.write_text(json.dumps(headline, indent=1) + "\n")
    with atomic_file(reports_dir / "generalisation.md") as tmp:
        tmp.write_text(markdown(report))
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
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib.pyplot as plt

    blocks = list(report["blocks"])
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
    panels = {"s_hlp": "s_HLP", "exact": "exact moved set", "jaccard": "Jaccard of moved"}
    for ax, (key, title) in zip(axes, panels.items(), strict=True):
        for j, method in enumerate(METHODS):
            values = [report["blocks"][b]["methods"][method][key] or 0.0 for b in blocks]
            errors = [
                (report["blocks"][b]["methods"][method][f"{key}_folds"] or [0, 0])[1]
                for b in blocks
            ]
            x = np.arange(len(blocks)) + (j - (len(METHODS) - 1) / 2) * 0.2
            ax.bar(x, values, 0.2, yerr=errors, capsize=3, label=method)
        ax.set_xticks(np.arange(len(blocks)), blocks)
        ax.set_ylim(0, 1)
        ax.set_title(title)
    axes[0].legend(loc="upper right")
    axes[0].set_ylabel("mean over test trials (± std over folds)")
    fig.tight_layout()
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


def markdown(report: dict) -> str:
    lines = [
        "# Beyond the two-row lab: every block in the generalised model",
        "",
        "Generated by `hlp evaluate` (mode `general`): every successful trial of each fold's "
        "test participants, planned in the generalised model (rows found from the objects) and "
        "scored against the person. Means over test trials (mean ± std over folds in brackets). "
        "HLP beside the straight-line rule and a random valid plan, scored the same way; "
        "hlp_oracle is not a planner but a diagnostic: for each trial the best, for that "
        "person, of the candidate paths HLP chose among (the ceiling of its selection).",
        "",
        "| block | method | trials | planned | s_HLP | I(D) | I(E) | exact moved set | Jaccard |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for block, entry in report["blocks"].items():
        for method, r in entry["methods"].items():
            cells = []
            for k in METRICS:
                v, f = r[k], r[f"{k}_folds"]
                cells.append(
                    "–" if v is None else f"{v:.3f}" + (f" ({f[0]:.3f} ± {f[1]:.3f})" if f else "")
                )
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
    lines += [
        "",
        "## Targets (issue 11)",
        "",
        "| target | measured | wanted | met |",
        "|---|---|---|---|",
    ]
    for name, t in report["targets"].items():
        lines.append(
            f"| {name} | {t['value']:.3f} | {t['target']} | {'yes' if t['met'] else 'no'} |"
        )
    lines += [
        "",
        "## Where the agreement is lost",
        "",
        "How often each method decides to move an obstacle in a row, against the people, and",
        "how many obstacles it moves per trial; the selection gap is hlp_oracle's s_HLP minus",
        "HLP's: what choosing among HLP's own candidates like the person would add.",
        "",
        "| block | rows decided object: people | hlp | line | random | obstacles moved per"
        " trial: people | hlp | line | selection gap (s_HLP) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for block, entry in report["blocks"].items():
        m, people = entry["methods"], entry["human"]
        share = [people["object_row_share"]] + [
            m[k]["object_row_share"] for k in ("hlp", "line", "random")
        ]
        moved = [people["moved_mean"], m["hlp"]["moved_mean"], m["line"]["moved_mean"]]
        gap = m["hlp_oracle"]["s_hlp"] - m["hlp"]["s_hlp"]
        lines.append(
            f"| {block} | " + " | ".join(f"{v:.2f}" for v in share + moved) + f" | {gap:.3f} |"
        )
    return "\n".join(lines) + "\n"
