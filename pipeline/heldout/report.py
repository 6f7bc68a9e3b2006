"""The scene-held-out report: reports/scene_heldout.json, .md, .csv (a DVC plot) and .png.

Per method (the learned selection, the paper's rule, the line rule, random) and for the
ceiling (the leave-one-out majority, pairwise agreement, the best single plan): the mean
s_HLP over the test trials, with a 95% percentile bootstrap interval over scenes (the
scenes resampled, every test trial of a drawn scene kept). The gap closed is
(learned - line) / (loo_majority - line), pooled over the test trials and per scene; a scene
where the line rule already is the majority has no gap to close.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.atomic import atomic_file
from pipeline.plan.heldout import CEILING, METHODS, table
from pipeline.provenance import stamped, versions

BOOTSTRAP, SEED = 10_000, 0


def _by_scene(values: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(per scene sums (scenes, columns), per scene counts (scenes,), scene names)."""
    g = values.groupby("scene", sort=True)
    return g.sum().to_numpy(float), g.size().to_numpy(float), list(g.groups)


def _boot(sums: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """(BOOTSTRAP, columns) pooled means over scenes drawn with replacement."""
    rng = np.random.default_rng(SEED)
    pick = rng.integers(0, len(counts), size=(BOOTSTRAP, len(counts)))
    return sums[pick].sum(axis=1) / counts[pick].sum(axis=1)[:, None]


def build(trials: pd.DataFrame, design: list[dict], mode: str) -> dict:
    """scene_heldout.json from the planned trials (run.with_ceilings) and the folds: over
    the test trials whose scene someone else did (the others counted)."""
    wide = trials.pivot_table(
        index=["participant", "trial", "scene"], columns="method", values="s_hlp"
    ).reset_index()
    firsts = trials.drop_duplicates(["participant", "trial"]).set_index(["participant", "trial"])
    keys = list(zip(wide["participant"], wide["trial"], strict=True))
    for c in CEILING:
        wide[c] = firsts.loc[keys, c].to_numpy(float) if len(wide) else []
    alone = int(wide["loo_majority"].isna().sum()) if len(wide) else 0
    wide = wide[wide["loo_majority"].notna()] if len(wide) else wide
    base = {
        "mode": mode,
        "protocol": "folds over the shared scenes and the participants together: a test "
        "trial's scene and person are both absent from every learner's and the selector's "
        "training, inner groups included",
        "folds": design,
        "trials": len(wide),
        "trials_without_others": alone,
        "interval": "95% percentile bootstrap over scenes",
    }
    if not len(wide):
        return {**base, "scenes": 0, "methods": {}, "ceiling": {}, "gap_closed": None,
                "gap_closed_ci": None, "scenes_without_headroom": 0, "per_scene": []}  # fmt: skip
    columns = [*[m for m in METHODS if m in wide], *CEILING]
    sums, counts, names = _by_scene(wide[["scene", *columns]])
    means = sums.sum(axis=0) / counts.sum()
    boot = _boot(sums, counts)
    lo, hi = np.quantile(boot, [0.025, 0.975], axis=0)
    at = {c: i for i, c in enumerate(columns)}

    def entry(c: str) -> dict:
        return {"s_hlp": float(means[at[c]]), "ci": [float(lo[at[c]]), float(hi[at[c]])]}

    gap = None
    head = means[at["loo_majority"]] - means[at["line"]] if "line" in at else 0.0
    if "hlp_learned" in at and head > 1e-9:
        heads = boot[:, at["loo_majority"]] - boot[:, at["line"]]
        closed = (boot[:, at["hlp_learned"]] - boot[:, at["line"]]) / np.where(
            heads > 1e-9, heads, np.nan
        )
        gap = (
            float((means[at["hlp_learned"]] - means[at["line"]]) / head),
            [float(x) for x in np.nanquantile(closed, [0.025, 0.975])],
        )
    per_scene = []
    for i, s in enumerate(names):
        m = sums[i] / counts[i]
        row = {"scene": s, "trials": int(counts[i]), **{c: float(m[at[c]]) for c in columns}}
        room = row["loo_majority"] - row["line"] if "line" in row else 0.0
        row["gap_closed"] = (
            float((row["hlp_learned"] - row["line"]) / room)
            if "hlp_learned" in row and room > 1e-9
            else None
        )
        per_scene.append(row)
    return {
        **base,
        "scenes": len(names),
        "methods": {m: entry(m) for m in METHODS if m in at},
        "ceiling": {c: entry(c) for c in CEILING},
        "gap_closed": None if gap is None else gap[0],
        "gap_closed_ci": None if gap is None else gap[1],
        "scenes_without_headroom": sum(r["gap_closed"] is None for r in per_scene),
        "per_scene": per_scene,
    }


def markdown(result: dict) -> str:
    """scene_heldout.md: the methods and the ceiling side by side, the gap closed."""
    g, ci = result["gap_closed"], result["gap_closed_ci"]
    lines = [
        "# Scenes nobody in training did: the planner against the people",
        "",
        f"Mode `{result['mode']}`. {result['protocol'].capitalize()}. {len(result['folds'])} "
        f"folds, {result['trials']} test trials on {result['scenes']} shared scenes that "
        f"others did too ({result['trials_without_others']} test trials on scenes nobody else "
        "did are not counted). Means over the test trials; the interval is a 95% bootstrap "
        "over scenes.",
        "",
        *table(result),
    ]
    if g is not None:
        lines += [
            "",
            f"The gap closed, (learned - line) / (majority - line): **{g:.2f}** "
            f"(95% interval {ci[0]:.2f} to {ci[1]:.2f}); "
            f"{result['scenes_without_headroom']} of {result['scenes']} scenes have no gap "
            "(the line rule's plan scores as well as the others' majority there).",
        ]
    lines += ["", "| scene | trials | learned | paper rule | line | majority | gap closed |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in result["per_scene"]:
        gc = "–" if r["gap_closed"] is None else f"{r['gap_closed']:.2f}"
        lines.append(
            f"| {r['scene']} | {r['trials']} | {r.get('hlp_learned', float('nan')):.3f} | "
            f"{r.get('hlp', float('nan')):.3f} | {r.get('line', float('nan')):.3f} | "
            f"{r['loo_majority']:.3f} | {gc} |"
        )
    lines += ["", "![s_HLP on held-out scenes, each method and the ceiling](scene_heldout.png)", ""]
    lines.append("Made with " + ", ".join(f"{k} {v}" for k, v in versions().items()) + ".")
    return "\n".join(lines) + "\n"


def plot(result: dict, path: Path) -> None:
    """Each method and the ceiling with its interval, the line rule as a reference line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    items = [(METHODS[m], result["methods"][m]) for m in METHODS if m in result["methods"]]
    items += [(f"ceiling: {CEILING[c]}", result["ceiling"][c]) for c in CEILING]
    fig, ax = plt.subplots(figsize=(9, 4.2))
    y = np.arange(len(items))[::-1]
    values = [r["s_hlp"] for _, r in items]
    err = [[r["s_hlp"] - r["ci"][0] for _, r in items], [r["ci"][1] - r["s_hlp"] for _, r in items]]
    colours = ["tab:green", "tab:olive", "tab:gray", "tab:red"][: len(result["methods"])]
    colours += ["tab:purple"] * len(CEILING)
    ax.barh(y, values, xerr=err, color=colours, capsize=3)
    ax.set_yticks(y, [t for t, _ in items])
    ax.set_xlim(0, 1)
    ax.set_xlabel("s_HLP on held-out scenes (95% bootstrap interval over scenes)")
    ax.set_title(
        f"Scenes nobody in training did: {result['trials']} trials, {result['scenes']} scenes"
    )
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def write(result: dict, trials: pd.DataFrame, reports_dir: Path) -> None:
    """The JSON, the Markdown, the DVC plot's CSV (one row a method) and the figure."""
    reports_dir.mkdir(parents=True, exist_ok=True)
    with atomic_file(reports_dir / "scene_heldout.json") as tmp:
        tmp.write_text(json.dumps(stamped(result), indent=2, allow_nan=False) + "\n")
    with atomic_file(reports_dir / "scene_heldout.md") as tmp:
        tmp.write_text(markdown(result))
    headline = {  # `dvc metrics show`: scenes nobody in training did, named in words
        "scene_heldout.s_hlp.learned_selection": round(result["methods"]["hlp_learned"]["s_hlp"], 4)
        if "hlp_learned" in result["methods"]
        else None,
        "scene_heldout.s_hlp.line_rule": round(result["methods"]["line"]["s_hlp"], 4)
        if "line" in result["methods"]
        else None,
        **{
            f"scene_heldout.s_hlp.ceiling_{name}": round(entry["s_hlp"], 4)
            for name, entry in result["ceiling"].items()
        },
        "scene_heldout.gap_closed": None
        if result["gap_closed"] is None
        else round(result["gap_closed"], 4),
        "scene_heldout.trials": result["trials"],
    }
    with atomic_file(reports_dir / "scene_heldout_metrics.json") as tmp:
        tmp.write_text(json.dumps(headline, indent=1, allow_nan=False) + "\n")
    entries = {**result["methods"], **result["ceiling"]}
    rows = [
        {"what": m, "s_hlp": round(r["s_hlp"], 4), "low": round(r["ci"][0], 4),
         "high": round(r["ci"][1], 4)}
        for m, r in entries.items()
    ]  # fmt: skip
    with atomic_file(reports_dir / "scene_heldout.csv") as tmp:
        pd.DataFrame(rows).to_csv(tmp, index=False)
    with atomic_file(reports_dir / "scene_heldout.png") as tmp:
        plot(result, tmp)
