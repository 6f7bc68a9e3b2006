"""Tables II and III from the deploy results: per condition and method, success under both
definitions with 95% Wilson intervals, planning times over strict successes, side effects,
the paired HLP-STO comparison, and a plot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from pipeline.params import CONDITIONS, METHODS

# The paper's Tables II and III (success [%], init / opt / total time [s], mean over successes).
PAPER = {
    "generalisation_1": {
        "hlp": {"success": 0.94, "init_s": 0.59, "opt_s": 0.97, "total_s": 1.56},
        "sto": {"success": 0.84, "init_s": 0.04, "opt_s": 17.84, "total_s": 17.88},
    },
    "generalisation_2_5": {
        "hlp": {"success": 0.93, "init_s": 0.60, "total_s": 2.30},
        "sto": {"success": 0.96, "total_s": 1.85},
    },
    "generalisation_2_7": {
        "hlp": {"success": 0.93, "init_s": 0.61, "total_s": 3.26},
        "sto": {"success": 0.96, "total_s": 3.68},
    },
    "generalisation_2_9": {
        "hlp": {"success": 0.95, "init_s": 0.63, "total_s": 6.53},
        "sto": {"success": 0.98, "total_s": 4.98},
    },
}
TIMES = ("init_s", "opt_s", "total_s")


def wilson(k: int, n: int, z: float = 1.96) -> list[float] | None:
    """95% Wilson score interval [low, high] of k successes in n trials (None for n = 0)."""
    if n == 0:
        return None
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [float(max(0.0, centre - half)), float(min(1.0, centre + half))]


def _mean(x: pd.Series) -> float | None:
    return float(x.mean()) if len(x) else None


def _median(x: pd.Series) -> float | None:
    return float(x.median()) if len(x) else None


def method_summary(g: pd.DataFrame) -> dict:
    """One cell of the table: a method's runs on a condition's scenes."""
    n, ok, strict = len(g), g[g["success"]], g[g["strict_success"]]
    with_corridor = g[g["corridor"]]
    return {
        "scenes": n,
        "successes": len(ok),
        "success_rate": len(ok) / n,
        "success_ci": wilson(len(ok), n),
        "strict_successes": len(strict),
        "strict_success_rate": len(strict) / n,
        "strict_success_ci": wilson(len(strict), n),
        **{k: _mean(strict[k]) for k in TIMES},
        **{f"{k}_median": _median(strict[k]) for k in TIMES},
        **{f"{k}_paper_success": _mean(ok[k]) for k in TIMES},
        "iterations_mean": float(g["iterations"].mean()),
        "toppled_scenes": int((g["toppled"] > 0).sum()),
        "displaced_mean": float(g["displaced"].mean()),
        "dropped_scenes": int((g["dropped"] > 0).sum()),
        "boundary_scenes": int((g["boundary"] > 0).sum()),
        "intruder_scenes": int((g["intruders"] > 0).sum()),
        "target_toppled_scenes": int(g["target_toppled"].sum()),
        "contact_scenes": int((g["contact_steps"] > 0).sum()),
        "corridor_scenes": len(with_corridor),
        "strict_rate_with_corridor": _mean(with_corridor["strict_success"].astype(float)),
        "strict_rate_without_corridor": _mean(g[~g["corridor"]]["strict_success"].astype(float)),
    }


def paired(df: pd.DataFrame, a: str = "hlp", b: str = "sto") -> dict:
    """Strict success of methods a and b on the same scenes: the four counts and McNemar's
    exact test (two-sided binomial test on the scenes where exactly one succeeds)."""
    wide = df.pivot_table(index="scene", columns="method", values="strict_success", aggfunc="first")
    if a not in wide or b not in wide:
        return {}
    wide = wide[[a, b]].dropna().astype(bool)
    only_a, only_b = int((wide[a] & ~wide[b]).sum()), int((~wide[a] & wide[b]).sum())
    test = stats.binomtest(only_a, only_a + only_b) if only_a + only_b else None
    return {
        "scenes": len(wide),
        "both": int((wide[a] & wide[b]).sum()),
        f"{a}_only": only_a,
        f"{b}_only": only_b,
        "neither": int((~wide[a] & ~wide[b]).sum()),
        "mcnemar_p": float(test.pvalue) if test else None,
    }


def summarise(df: pd.DataFrame) -> tuple[dict, dict]:
    """(table[condition][method], comparison[condition]) over the results rows."""
    table, comparison = {}, {}
    for condition in [c for c in CONDITIONS if c in set(df["condition"])]:
        rows = df[df["condition"] == condition]
        table[condition] = {
            m: method_summary(rows[rows["method"] == m])
            for m in METHODS
            if (rows["method"] == m).any()
        }
        comparison[condition] = paired(rows)
    return table, comparison


def _pct(v, ci=None) -> str:
    if v is None:
        return "–"
    text = f"{100 * v:.0f}%"
    return text + (f" [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]" if ci else "")


def _s(v) -> str:
    return "–" if v is None else f"{v:.2f}"


def markdown(report: dict) -> str:
    """Tables II and III in the paper's layout, both success definitions, the paper's values
    in brackets."""
    t, paper = report["table"], PAPER
    lines = [
        "# Robot experiments (Tables II and III)",
        "",
        "Generated by `hlp deploy`. Success rates with 95% Wilson intervals; times are means "
        "(medians in brackets) over strict successes; the paper's values in the `paper` "
        "columns. Methods: HLP and STO both run the same optimiser, from the HLP plan or "
        "from a straight line; LINE is the straight line with no optimisation (the floor).",
        "",
        f"- success (the paper's): {report['definitions']['success']}",
        f"- strict success (the headline): {report['definitions']['strict_success']}",
        "",
        "| condition | method | scenes | strict success | success | paper | init [s] | "
        "opt [s] | total [s] | paper total [s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c, methods in t.items():
        for m, r in methods.items():
            p = paper.get(c, {}).get(m, {})
            times = [f"{_s(r[k])} ({_s(r[k + '_median'])})" for k in TIMES]
            lines.append(
                f"| {c} | {m.upper()} | {r['scenes']} | "
                f"{_pct(r['strict_success_rate'], r['strict_success_ci'])} | "
                f"{_pct(r['success_rate'], r['success_ci'])} | {_pct(p.get('success'))} | "
                f"{' | '.join(times)} | {_s(p.get('total_s'))} |"
            )
    lines += [
        "",
        "## HLP against STO on the same scenes (strict success)",
        "",
        "| condition | scenes | both | HLP only | STO only | neither | McNemar p |",
        "|---|---|---|---|---|---|---|",
    ]
    for c, r in report["comparison"].items():
        if r:
            p = "–" if r["mcnemar_p"] is None else f"{r['mcnemar_p']:.3f}"
            lines.append(
                f"| {c} | {r['scenes']} | {r['both']} | {r['hlp_only']} | {r['sto_only']} | "
                f"{r['neither']} | {p} |"
            )
    lines += [
        "",
        "## Side effects (scenes)",
        "",
        "| condition | method | toppled | dropped | over the edge | in the hand | target "
        "knocked | displaced (mean) | iterations (mean) | strict, corridor / none |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c, methods in t.items():
        for m, r in methods.items():
            lines.append(
                f"| {c} | {m.upper()} | {r['toppled_scenes']} | {r['dropped_scenes']} | "
                f"{r['boundary_scenes']} | {r['intruder_scenes']} | "
                f"{r['target_toppled_scenes']} | {r['displaced_mean']:.2f} | "
                f"{r['iterations_mean']:.1f} | {_pct(r['strict_rate_with_corridor'])} "
                f"({r['corridor_scenes']}) / {_pct(r['strict_rate_without_corridor'])} |"
            )
    power = report.get("power", {})
    if power:
        lines += ["", "## Power checks of the evaluator", ""]
        for name, check in power.items():
            lines.append(
                f"- **{name}**: {check['summary']} ({'holds' if check['holds'] else 'FAILS'})"
            )
    lines += ["", "![success per method and condition](robot_success.png)", ""]
    return "\n".join(lines) + "\n"


def plot(report: dict, path: str | Path) -> None:
    """Success rates with their 95% intervals per condition and method (both definitions)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = report["table"]
    conditions = list(t)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    colours = {"hlp": "tab:green", "sto": "tab:blue", "line": "tab:gray"}
    for ax, (key, title) in zip(
        axes,
        (("strict_success", "strict success"), ("success", "success (the paper's)")),
        strict=True,
    ):
        for j, m in enumerate(METHODS):
            xs, ys, err = [], [], [[], []]
            for i, c in enumerate(conditions):
                r = t[c].get(m)
                if r is None:
                    continue
                rate, ci = r[f"{key}_rate"], r[f"{key}_ci"]
                xs.append(i + (j - 1) * 0.25)
                ys.append(rate)
                err[0].append(rate - ci[0])
                err[1].append(ci[1] - rate)
            ax.errorbar(xs, ys, yerr=err, fmt="o", capsize=4, color=colours[m], label=m.upper())
        for i, c in enumerate(conditions):
            for m, dx in (("hlp", -0.25), ("sto", 0.0)):
                p = PAPER.get(c, {}).get(m, {}).get("success")
                if key == "success" and p is not None:
                    ax.plot(i + dx, p, marker="x", color=colours[m], alpha=0.6)
        ax.set_xticks(
            range(len(conditions)), [c.replace("generalisation_", "Gen ") for c in conditions]
        )
        ax.set_title(title + (" (x: the paper)" if key == "success" else ""))
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("share of scenes (95% Wilson interval)")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
