"""Tables II and III from the deploy results: per condition and method, success under both
definitions with 95% Wilson intervals, times over strict successes (with their n), CPU
seconds, side effects; the paired HLP-STO comparison and its verdict (stats.py); the anytime
curves; the paper's claims checked; plots."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.deploy import stats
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
CPU = ("init_cpu_s", "opt_cpu_s")
PREREGISTERED_SCENES = 100  # N a condition, fixed before the full sweep (docs/decisions.md)
BUDGET_POINTS = 121  # budgets of the anytime curves, 0 to the budget
# The paper's claims (Table II), checked on Generalisation I whichever way the data fall.
CLAIM_SUCCESS_MARGIN = 0.10  # HLP's strict success at least STO's + 10 points
CLAIM_TIME_RATIO = 0.2  # HLP's time to strict success at most 1/5 of STO's (paired)


def wilson(k: int, n: int, z: float = 1.96) -> list[float] | None:
    """95% Wilson score interval [low, high] of k successes in n trials (None for n = 0)."""
    if n == 0:
        return None
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    low = 0.0 if k == 0 else float(max(0.0, centre - half))
    return [low, 1.0 if k == n else float(min(1.0, centre + half))]


def _mean(x: pd.Series) -> float | None:
    return float(x.mean()) if len(x) else None


def _median(x: pd.Series) -> float | None:
    return float(x.median()) if len(x) else None


def _mean_ci(x: pd.Series) -> list[float] | None:
    """95% bootstrap interval of a mean (None below 2 values)."""
    return stats.bootstrap_mean(x.dropna().to_numpy(float))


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
        "times_over": "strict successes",
        **{k: _mean(strict[k]) for k in TIMES},
        **{f"{k}_ci": _mean_ci(strict[k]) for k in TIMES},
        **{k: _mean(strict[k]) for k in CPU},
        "steps_to_strict_median": _median(strict["steps_to_strict"].astype(float)),
        "opt_cpu_s_all_runs": float(g["opt_cpu_s"].sum()),
        "step_cpu_us": _median(g["step_cpu_us"].dropna()),
        "capped_runs": int(g["capped"].sum()),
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


def summarise(df: pd.DataFrame, budget_steps: int) -> tuple[dict, dict]:
    """(table[condition][method], comparison[condition]) over the results rows; the
    comparison is HLP against STO on the same scenes (stats.compare)."""
    table = {}
    for condition in [c for c in CONDITIONS if c in set(df["condition"])]:
        rows = df[df["condition"] == condition]
        table[condition] = {
            m: method_summary(rows[rows["method"] == m])
            for m in METHODS
            if (rows["method"] == m).any()
        }
    comparison = stats.compare(df, budget_steps) if {"hlp", "sto"} <= set(df["method"]) else {}
    return table, comparison


def anytime(df: pd.DataFrame, budget_steps: int) -> pd.DataFrame:
    """Long table (condition, method, budget_ksteps, share): the share of scenes solved
    (strict) within each budget, from the one run."""
    budgets = np.linspace(0, budget_steps, BUDGET_POINTS)
    parts = []
    for (c, m), g in df.groupby(["condition", "method"], sort=False):
        parts.append(
            pd.DataFrame(
                {
                    "condition": c,
                    "method": m,
                    "budget_ksteps": budgets / 1000,
                    "share": stats.anytime(g, budgets),
                }
            )
        )
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def _against(interval: list[float], threshold: float, at_least: bool) -> str:
    """A claim 'value >= threshold' (at_least) or '<= threshold' against a 95% interval."""
    low, high = interval
    if (low >= threshold) if at_least else (high <= threshold):
        return "supported"
    if (high < threshold) if at_least else (low > threshold):
        return "contradicted"
    return "not decided"


def claims(comparison: dict) -> dict:
    """The paper's two Generalisation I claims against the paired results: supported,
    contradicted or not decided, with the numbers; not tested in a smoke run (a bootstrap
    over a few scenes tests nothing)."""
    r = comparison.get("generalisation_1")
    if not r:
        return {}
    ratio = r["cpu_ratio"]
    if r["scenes"] < PREREGISTERED_SCENES:
        success = time = f"not tested: {r['scenes']} scenes, a smoke run"
    else:
        success = _against(r["difference_ci"], CLAIM_SUCCESS_MARGIN, at_least=True)
        time = _against(ratio["ci"] or [np.nan, np.nan], CLAIM_TIME_RATIO, at_least=False)
    return {
        "success": {
            "claim": f"HLP's strict success >= STO's + {100 * CLAIM_SUCCESS_MARGIN:.0f} points",
            "difference": r["difference"],
            "difference_ci": r["difference_ci"],
            "verdict": success,
        },
        "time": {
            "claim": f"HLP's time to strict success <= {CLAIM_TIME_RATIO:g} x STO's (paired, "
            "CPU seconds, a failure censored at the budget)",
            "ratio": ratio["ratio"],
            "ci": ratio["ci"],
            "verdict": time,
        },
    }


def conclusions(report: dict) -> list[str]:
    """What the run can and cannot conclude, in words."""
    n = min((r["scenes"] for r in report["comparison"].values()), default=0)
    lines = []
    if n < PREREGISTERED_SCENES:
        lines.append(
            f"**A smoke run that decides nothing**: {n} scenes a condition, against the "
            f"{PREREGISTERED_SCENES} pre-registered. It shows the evaluator runs; its "
            "differences are within noise. The full sweep's report is reports/full/robot.md."
        )
    for c, r in report["comparison"].items():
        v = r["verdict"]
        diff = 100 * r["difference"]
        lo, hi = (100 * x for x in r["difference_ci"])
        p = "–" if r["holm_p"] is None else f"{r['holm_p']:.3g}"
        who = (
            f"decided for {v['strict_success'].upper()}"
            if v["strict_success"]
            else "not decided at this n"
        )
        ratio = r["cpu_ratio"]
        ci = ratio["ci"]
        faster = (
            f"{v['faster'].upper()} is faster" if v["faster"] else "neither is faster at this n"
        )
        lines.append(
            f"{c}: strict success HLP - STO = {diff:+.0f} points [{lo:+.0f}, {hi:+.0f}] over "
            f"{r['scenes']} paired scenes (Holm p {p}): {who}. Time to strict success, "
            f"HLP / STO = {ratio['ratio']:.2f} [{ci[0]:.2f}, {ci[1]:.2f}] (CPU seconds, "
            f"failures censored at the budget): {faster}."
        )
    rising = _still_rising(report)
    if rising:
        lines.append(
            "The budget binds: in the last quarter of the budget the share solved still rose by "
            + ", ".join(rising)
            + ". A larger budget would raise these rates; the comparison holds at this one."
        )
    for name, c in report.get("claims", {}).items():
        if name == "success":
            lo, hi = (100 * x for x in c["difference_ci"])
            lines.append(
                f"The paper's claim that {c['claim']} on Generalisation I: {c['verdict']} "
                f"(measured {100 * c['difference']:+.0f} points [{lo:+.0f}, {hi:+.0f}])."
            )
        else:
            ci = c["ci"]
            lines.append(
                f"The paper's claim that {c['claim']} on Generalisation I: {c['verdict']} "
                f"(measured {c['ratio']:.2f} [{ci[0]:.2f}, {ci[1]:.2f}])."
            )
    return lines


def _pct(v, ci=None) -> str:
    if v is None:
        return "–"
    text = f"{100 * v:.0f}%"
    return text + (f" [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]" if ci else "")


def _s(v) -> str:
    return "–" if v is None else f"{v:.2f}"


def _ci(ci, fmt="{:.2f}") -> str:
    return "" if not ci else " [" + ", ".join(fmt.format(x) for x in ci) + "]"


def _ratio(r: dict) -> str:
    """A paired time ratio with its interval (stats.time_ratio)."""
    return "–" if r["ratio"] is None else f"{r['ratio']:.2f}{_ci(r['ci'])}"


def markdown(report: dict) -> str:
    """The verdicts in words, then Tables II and III in the paper's layout (both success
    definitions, the paper's values beside), the paired comparison, the budgets, side
    effects and the power checks."""
    t, paper = report["table"], PAPER
    budget = report["params"]["budget_steps"]
    lines = [
        "# Robot experiments (Tables II and III)",
        "",
        "Generated by `hlp deploy`. HLP and STO run the same optimiser, from the HLP plan or "
        "from a straight line; LINE is the straight line with no optimisation (the floor). "
        f"Every run has the same budget, {budget:,} simulation steps over its rollouts "
        f"({report['params']['samples']} rollouts an iteration, patience "
        f"{report['params']['patience']} iterations), so the outcomes do not depend on the "
        "machine; CPU seconds are this machine's.",
        "",
        f"- success (the paper's): {report['definitions']['success']}",
        f"- strict success (the headline): {report['definitions']['strict_success']}",
        "",
        "## What this run can and cannot conclude",
        "",
        *[f"- {line}" for line in conclusions(report)],
        "",
        "The decision rule, fixed before the full sweep: strict success is decided for a "
        f"method when McNemar's exact test, Holm-corrected over the conditions, gives p < "
        f"{stats.ALPHA}; a method is faster when the paired ratio's bootstrap interval "
        f"(Bonferroni level over the conditions) excludes 1. N = {PREREGISTERED_SCENES} "
        "scenes a condition was fixed from the power calculation below.",
        "",
        "## Success, and time over strict successes",
        "",
        "Times are means over a method's strict successes (n = the strict count) with 95% "
        "bootstrap intervals; the paper's times are over its successes. CPU: this process's CPU "
        "seconds (the rollout threads included).",
        "",
        "| condition | method | scenes | strict success | success | paper | init [s] | "
        "opt [s] | total [s] (95%) | opt CPU [s] | paper total [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c, methods in t.items():
        for m, r in methods.items():
            p = paper.get(c, {}).get(m, {})
            lines.append(
                f"| {c} | {m.upper()} | {r['scenes']} | "
                f"{_pct(r['strict_success_rate'], r['strict_success_ci'])} | "
                f"{_pct(r['success_rate'], r['success_ci'])} | {_pct(p.get('success'))} | "
                f"{_s(r['init_s'])} | {_s(r['opt_s'])} | "
                f"{_s(r['total_s'])}{_ci(r['total_s_ci'])} | {_s(r['opt_cpu_s'])} | "
                f"{_s(p.get('total_s'))} |"
            )
    lines += [
        "",
        "## HLP against STO on the same scenes",
        "",
        "Strict success: the four counts, the paired difference with a 95% bootstrap "
        "interval, McNemar's exact p and Holm's. Time to strict success: the geometric mean "
        "of the per-scene ratio HLP / STO, a failure censored at the budget, in simulation "
        "steps (the same on any machine) and in CPU seconds (init included), with bootstrap "
        "intervals at the Bonferroni level.",
        "",
        "| condition | scenes | both | HLP only | STO only | neither | HLP - STO | McNemar p "
        "| Holm p | steps ratio | CPU ratio | CPU ratio, both solved | verdict |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c, r in report["comparison"].items():
        v = r["verdict"]
        d = r["difference"]
        rs, rc, rb = r["steps_ratio"], r["cpu_ratio"], r["cpu_ratio_both_solved"]

        points = [100 * x for x in r["difference_ci"]]
        p = "–" if r["mcnemar_p"] is None else f"{r['mcnemar_p']:.3g}"
        h = "–" if r["holm_p"] is None else f"{r['holm_p']:.3g}"
        verdict = (
            f"success: {v['strict_success'].upper()}" if v["strict_success"] else "success: –"
        ) + (f"; faster: {v['faster'].upper()}" if v["faster"] else "; faster: –")
        lines.append(
            f"| {c} | {r['scenes']} | {r['both']} | {r['a_only']} | {r['b_only']} | "
            f"{r['neither']} | {100 * d:+.0f}{_ci(points, '{:+.0f}')} | {p} | {h} | "
            f"{_ratio(rs)} | {_ratio(rc)} | {_ratio(rb)} (n {rb['scenes']}) | "
            f"{verdict} |"
        )
    power = report.get("design", {})
    if power:
        lines += [
            "",
            "## The design's power",
            "",
            f"McNemar's exact test at {stats.ALPHA} with {power['scenes']} paired scenes, "
            "simulated: "
            + "; ".join(
                f"{100 * x['difference']:.0f} points with {100 * x['discordant']:.0f}% "
                f"discordant scenes: power {x['power']:.2f}"
                for x in power["cases"]
            )
            + ".",
        ]
    lines += [
        "",
        "## The budget",
        "",
        "Share of scenes solved (strict) within a budget (reports/robot_anytime.csv, a DVC "
        "plot): read at a smaller budget, the same run says what a cheaper sweep would "
        "have found.",
        "",
        "| condition | method | "
        + " | ".join(f"{b // 1000}k" for b in _budget_marks(budget))
        + " | median steps to strict | CPU us / step | runs capped |",
        "|---|---|" + "---|" * (len(_budget_marks(budget)) + 3),
    ]
    shares = _shares_at(report, _budget_marks(budget))
    for c, methods in t.items():
        for m, r in methods.items():
            marks = [_pct(x) for x in shares.get((c, m), [None] * len(_budget_marks(budget)))]
            med = r["steps_to_strict_median"]
            us = r["step_cpu_us"]
            lines.append(
                f"| {c} | {m.upper()} | {' | '.join(marks)} | "
                f"{'–' if med is None else f'{med:,.0f}'} | {'–' if us is None else f'{us:.0f}'}"
                f" | {r['capped_runs']} |"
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
    checks = report.get("power", {})
    if checks:
        lines += ["", "## Power checks of the evaluator", ""]
        for name, check in checks.items():
            state = "holds" if check["holds"] else "FAILS"
            if check.get("shown") is False:
                state = "not shown at this n: its 95% interval reaches the limit"
            lines.append(f"- **{name}**: {check['summary']} ({state})")
    lines += [
        "",
        "![success per method and condition](robot_success.png)",
        "",
        "![share solved within a budget](robot_anytime.png)",
        "",
    ]
    return "\n".join(lines) + "\n"


def _shares_at(report: dict, budgets: list[int]) -> dict[tuple[str, str], list[float | None]]:
    """{(condition, method): the anytime share solved at each of `budgets` [steps]} (None
    where the curve has no point at that budget)."""
    at = {
        (x["condition"], x["method"], round(x["budget_ksteps"] * 1000)): x["share"]
        for x in report.get("anytime", [])
    }
    curves = dict.fromkeys((c, m) for c, m, _ in at)
    return {(c, m): [at.get((c, m, round(b))) for b in budgets] for c, m in curves}


def _still_rising(report: dict, at_least: float = 0.05) -> list[str]:
    """'+7 points (STO, generalisation_1)' for every curve that rose by `at_least` or more
    over the last quarter of the budget."""
    budget = report["params"]["budget_steps"]
    out = []
    for (c, m), (start, end) in _shares_at(report, [3 * budget / 4, budget]).items():
        if start is not None and end is not None and end - start >= at_least:
            out.append(f"{100 * (end - start):+.0f} points ({m.upper()}, {c})")
    return out


def _budget_marks(budget: int) -> list[int]:
    """Budgets shown in the Markdown table: a quarter, a half, three quarters, all."""
    return [budget * k // 4 for k in (1, 2, 3, 4)]


def design(scenes: int) -> dict:
    """The power of McNemar's test with `scenes` pairs for a few plausible effects."""
    cases = [(0.15, 0.35), (0.15, 0.25), (0.10, 0.30), (0.20, 0.40)]
    out = []
    for difference, discordant in cases:
        a_only, b_only = (discordant + difference) / 2, (discordant - difference) / 2
        out.append(
            {
                "difference": difference,
                "discordant": discordant,
                "power": stats.mcnemar_power(scenes, a_only, b_only),
            }
        )
    return {"scenes": scenes, "cases": out}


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
                err[0].append(max(0.0, rate - ci[0]))  # 0 at k = 0 or n, up to rounding
                err[1].append(max(0.0, ci[1] - rate))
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


def plot_anytime(curves: pd.DataFrame, path: str | Path) -> None:
    """The share of scenes solved (strict) within each budget, a panel per condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    conditions = list(dict.fromkeys(curves["condition"]))
    fig, axes = plt.subplots(
        1, len(conditions), figsize=(3.2 * len(conditions) + 1, 3.6), sharey=True, squeeze=False
    )
    colours = {"hlp": "tab:green", "sto": "tab:blue", "line": "tab:gray"}
    for ax, c in zip(axes[0], conditions, strict=True):
        for m in METHODS:
            g = curves[(curves["condition"] == c) & (curves["method"] == m)]
            if len(g):
                ax.step(
                    g["budget_ksteps"], g["share"], where="post", color=colours[m], label=m.upper()
                )
        ax.set_title(c.replace("generalisation_", "Gen "))
        ax.set_xlabel("budget [thousand simulation steps]")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("share of scenes solved (strict)")
    axes[0][0].legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
