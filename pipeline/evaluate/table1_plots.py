"""Table I's plots: s_HLP per held-out participant, each mode's decision confusion, s_HLP
against the participant's obstacle rate."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.atomic import atomic_file


def plots(df: pd.DataFrame, modes, reports_dir: Path, style: pd.DataFrame) -> None:
    """The PNGs beside their CSVs; `style` is `table1.participant_style(df)`."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib.pyplot as plt

    per_p = df.groupby(["participant", "mode"])["s_hlp"].mean().unstack()
    ax = per_p.plot.bar(figsize=(10, 4), ylim=(0, 1), ylabel="mean s_HLP", rot=90)
    ax.set_title("s_HLP per held-out participant")
    plt.tight_layout()
    plt.savefig(reports_dir / "s_hlp_by_participant.png", dpi=100)
    plt.close()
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
