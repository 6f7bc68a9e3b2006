"""Calibration to a new person from k of their own demos (`pipeline/core/calibration.py`),
reported apart from Table I because it uses the test person's demos.

Protocol (params `evaluate`: `calibration_ks`, `calibration_draws`, `calibration_seed`), per
fold of the learned selection's mode and per test participant, `draws` times: shuffle the
person's segmented demos; the demos after the first max(ks) are scored; the first k
calibrate (fit the person's obstacle bias); s_HLP of the calibrated learned selection on the
scored demos, for every k in ks (the same scored demos for every k, so k = 0, the learned
selection as it is, is the baseline of the same trials).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.core import calibration as C
from pipeline.plan.harness import element_agreements


def candidate_rows(fold: int, demo, result, selector) -> list[dict]:
    """Every candidate path of one demo planned with the learned selection (`result`, its
    `plan`, as `planning.evaluate_fold` makes it): its learned-selector score, the obstacles
    it moves and its s_HLP against the person."""
    opts = result.options
    scores = [np.round(selector.score(f), 12) if len(f) else np.zeros(0) for f in opts.features]
    agree = element_agreements(demo, opts.rows)
    # the paths the selection chooses among: every combination, or the paper's candidates
    paths = (
        itertools.product(*map(range, map(len, opts.rows))) if selector.wide else opts.paper_paths
    )
    return [
        {
            "fold": fold,
            "participant": demo.participant,
            "trial": demo.trial,
            "candidate": k,
            "score": float(sum(scores[r][i] for r, i in enumerate(path))),
            "objects": sum(opts.rows[r][i].kind == "object" for r, i in enumerate(path)),
            "s_hlp": float(np.mean([agree[r][i] for r, i in enumerate(path)])) if path else 1.0,
        }
        for k, path in enumerate(paths)
    ]


def _arrays(df: pd.DataFrame):
    return (
        df["trial"].to_numpy(),
        df["score"].to_numpy(float),
        df["objects"].to_numpy(float),
        df["s_hlp"].to_numpy(float),
    )


def curve(cands: pd.DataFrame, ks, draws: int, seed: int) -> pd.DataFrame:
    """Rows (fold, participant, draw, k, bias, s_hlp, scored) of the protocol above; a
    person with no more than max(ks) demos is left out (and counted by `report`)."""
    rows = []
    cands = cands.sort_values(["fold", "participant", "trial", "candidate"], kind="stable")
    people = sorted(cands["participant"].unique())
    for (fold, p), g in cands.groupby(["fold", "participant"], sort=True):
        trials = np.unique(g["trial"].to_numpy())
        if len(trials) <= max(ks):
            continue
        for draw in range(draws):
            rng = np.random.default_rng([seed, int(fold), people.index(p), draw])
            order = rng.permutation(trials)
            scored = g[g["trial"].isin(order[max(ks) :])]
            for k in ks:
                bias = C.fit_bias(*_arrays(g[g["trial"].isin(order[:k])]))
                s = C.score_with_bias(*_arrays(scored), bias)
                rows.append(
                    {
                        "fold": int(fold),
                        "participant": p,
                        "draw": draw,
                        "k": k,
                        "bias": bias,
                        "s_hlp": float(s.mean()),
                        "scored": len(s),
                    }
                )
    return pd.DataFrame(rows)


def report(cands: pd.DataFrame, rows: pd.DataFrame, mode: str, ks, draws: int) -> dict:
    """s_HLP against k: the mean over each fold's participants and draws, then the mean
    and standard deviation over folds (None where nobody was scored)."""
    if rows.empty:  # nobody has more than max(ks) demos (the sample data)
        rows = pd.DataFrame(columns=["fold", "participant", "draw", "k", "bias", "s_hlp", "scored"])
    per_fold = rows.groupby(["k", "fold"])["s_hlp"].mean().unstack("fold").reindex(list(ks))
    bias = rows.groupby("k")["bias"].mean().reindex(list(ks))
    people = int(cands.groupby("fold")["participant"].nunique().sum())
    kept = int(rows.groupby("fold")["participant"].nunique().sum()) if len(rows) else 0

    def clean(values) -> list:
        return [None if pd.isna(v) else round(float(v), 6) for v in values]

    return {
        "mode": mode,
        "selection": "learned, plus a per-person obstacle bias fitted on k of their demos",
        "ks": [int(k) for k in ks],
        "draws": draws,
        "participants": people,
        "participants_left_out": people - kept,
        "scored_trials_per_draw": int(rows[rows["k"] == 0]["scored"].sum() / draws),
        "s_hlp_mean": clean(per_fold.mean(axis=1)),
        "s_hlp_std": clean(per_fold.std(axis=1, ddof=1)),
        "bias_mean": clean(bias),
    }


def markdown(rep: dict) -> str:
    lines = [
        "# Calibration to a new person from k of their own demos",
        "",
        f"Mode {rep['mode']}; {rep['selection']} (`pipeline/core/calibration.py`). This uses",
        "the test person's demos, so it is not Table I's protocol. Each person's demos are",
        f"shuffled {rep['draws']} times; the demos after the first {max(rep['ks'])} are scored",
        "(the same ones for every k), the first k calibrate. Mean over each fold's people and",
        "draws, then mean ± sd over the 5 folds.",
        "",
        f"{rep['participants']} test participants,"
        f" {rep['participants_left_out']} left out (too few demos);"
        f" {rep['scored_trials_per_draw']} scored trials per draw.",
        "",
        "| k | s_HLP | mean bias |",
        "|---|---|---|",
    ]
    for k, m, s, b in zip(
        rep["ks"], rep["s_hlp_mean"], rep["s_hlp_std"], rep["bias_mean"], strict=True
    ):
        if m is None:
            lines.append(f"| {k} | (nobody scored) | |")
        else:
            lines.append(f"| {k} | {m:.3f} ± {s or 0.0:.3f} | {b:+.3f} |")
    return "\n".join(lines) + "\n"


def plot(rows: pd.DataFrame, path: Path, ks) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    if rows.empty:
        ax.text(0.5, 0.5, f"no test participant has more than {max(ks)} demos", ha="center")
        fig.savefig(path, dpi=120, format="png")
        plt.close(fig)
        return
    per_fold = rows.groupby(["k", "fold"])["s_hlp"].mean().unstack("fold")
    ks = per_fold.index.to_numpy()
    ax.errorbar(
        ks,
        per_fold.mean(axis=1),
        yerr=1.96 * per_fold.std(axis=1, ddof=1) / np.sqrt(per_fold.shape[1]),
        marker="o",
        capsize=3,
        label="learned + per-person obstacle bias",
    )
    ax.set_xscale("symlog", linthresh=1)
    ax.set_xticks(ks, [str(k) for k in ks])
    ax.set_xlim(-0.3, ks.max() * 1.3)
    ax.set_xlabel("calibration demos of the test person (k)")
    ax.set_ylabel("s_HLP on the person's other demos (95% interval over folds)")
    ax.set_title("Calibration to a new person (corrected mode, 5 folds)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)
