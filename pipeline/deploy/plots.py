"""The robot report's figures, from robot.json: success per method and condition (three
definitions, one kind of interval), and the share of clean successes after each iteration."""

from __future__ import annotations

from pathlib import Path

from pipeline.params import METHODS

COLOURS = {"hlp": "tab:green", "sto": "tab:blue", "corridor": "tab:orange", "line": "tab:gray"}
LABELS = {
    "hlp": "HLP (its plan, optimised)",
    "sto": "STO (the straight line, optimised)",
    "corridor": "CORRIDOR (the free corridor, optimised)",
    "line": "LINE (the straight line, not optimised)",
}
PANELS = (
    ("clean_success", "clean success (the headline)"),
    ("strict_success", "strict success"),
    ("success", "success (the paper's; x: the paper's value)"),
)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _short(condition: str) -> str:
    return condition.replace("generalisation_1", "Gen I").replace("generalisation_2_", "Gen II-")


def _n(report: dict) -> str:
    p = report["params"]
    return f"n = {p['scenes']} scenes a condition x {p['seeds']} seed(s)"


def plot(report: dict, path: str | Path) -> None:
    """Success rates per condition and method with their 95% bootstrap intervals over scenes."""
    from pipeline.deploy.report import PAPER

    plt = _pyplot()
    table = report["table"]
    conditions = list(table)
    methods = [m for m in METHODS if any(m in table[c] for c in conditions)]
    fig, axes = plt.subplots(1, len(PANELS), figsize=(15, 4.6), sharey=True)
    width = 0.8 / max(1, len(methods))
    for ax, (key, title) in zip(axes, PANELS, strict=True):
        for j, m in enumerate(methods):
            xs, ys, err = [], [], [[], []]
            for i, c in enumerate(conditions):
                r = table[c].get(m)
                if r is None:
                    continue
                rate, ci = r[f"{key}_rate"], r[f"{key}_ci"] or [r[f"{key}_rate"]] * 2
                xs.append(i + (j - (len(methods) - 1) / 2) * width)
                ys.append(rate)
                err[0].append(max(0.0, rate - ci[0]))
                err[1].append(max(0.0, ci[1] - rate))
                paper = PAPER.get(c, {}).get(m, {}).get("success")
                if key == "success" and paper is not None:
                    ax.plot(xs[-1], paper, marker="x", color=COLOURS[m], ms=8)
            ax.errorbar(xs, ys, yerr=err, fmt="o", capsize=4, color=COLOURS[m], label=LABELS[m])
        ax.set_xticks(range(len(conditions)), [_short(c) for c in conditions])
        ax.set_title(title)
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("share of scenes (95% bootstrap interval over scenes)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(methods), frameon=False)
    fig.suptitle(f"Robot success per method and condition ({report['run']} run, {_n(report)})")
    fig.tight_layout(rect=(0, 0.08, 1, 0.95))
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def plot_anytime(report: dict, path: str | Path) -> None:
    """The share of runs whose kept sequence is a clean success after each number of
    iterations, a panel per condition."""
    plt = _pyplot()
    curves = report["anytime"]
    conditions = list(dict.fromkeys(x["condition"] for x in curves))
    fig, axes = plt.subplots(
        1, max(1, len(conditions)), figsize=(3.4 * max(1, len(conditions)) + 1, 4.2),
        sharey=True, squeeze=False,
    )  # fmt: skip
    for ax, c in zip(axes[0], conditions, strict=False):
        for m in METHODS:
            pts = [x for x in curves if x["condition"] == c and x["method"] == m]
            if pts:
                ax.step([x["iterations"] for x in pts], [x["share"] for x in pts],
                        where="post", color=COLOURS[m], label=LABELS[m])  # fmt: skip
        ax.set_title(_short(c))
        ax.set_xlabel("optimiser iterations")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("share of runs, clean success")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), frameon=False)
    fig.suptitle(f"Clean successes after each iteration ({report['run']} run, {_n(report)})")
    fig.tight_layout(rect=(0, 0.1, 1, 0.93))
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
