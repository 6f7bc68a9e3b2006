"""Does the general mode's selector gain from learning on every block? Measured on the
training participants only.

For each fold's selector (`selectors/general/fold_<k>`), its own chosen recipe (the card's
`choice`) is fitted on the other inner groups' candidate rows of (a) every block, (b) the
block it is scored on only, and scored on each held-out inner group block by block (the s_HLP
of the paths it picks). The fold's test participants are never read.

    python scripts/selector_blocks.py [--selectors selectors]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.learning import selector as S


def held_out_scores(rows: pd.DataFrame, option: S.Option) -> dict[str, dict[str, float]]:
    """{block: {'every block': s_HLP, 'own block': s_HLP}} over the held-out inner groups."""
    if not option.wide:
        rows = rows[rows["paper"]]
    out: dict[str, dict[str, list]] = {}
    for block in sorted(rows["block"].unique()):
        scored = {"every block": np.zeros(0), "own block": np.zeros(0)}
        parts = []
        for g in sorted(rows["group"].unique()):
            test = rows[(rows["group"] == g) & (rows["block"] == block)]
            if not len(test):
                continue
            train = rows[rows["group"] != g]
            x = test[option.columns()].to_numpy(float)
            every = S.fit(train, option).predict(x)
            own = S.fit(train[train["block"] == block], option).predict(x)
            parts.append((test, every, own))
        test = pd.concat([p[0] for p in parts])
        for name, k in (("every block", 1), ("own block", 2)):
            scored[name] = S.chosen_s_hlp(test, np.concatenate([p[k] for p in parts]))
        out[block] = scored
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--selectors", type=Path, default=Path("selectors"))
    args = ap.parse_args()
    folds = sorted((args.selectors / "general").glob("fold_*"))
    results = []
    for folder in folds:
        card = json.loads((folder / "selector.json").read_text())
        rows = pd.read_parquet(folder / "candidates.parquet")
        results.append(held_out_scores(rows, S.option_of(card)))
        print(f"{folder.name}: {json.dumps(results[-1])}")
    print("mean over folds (s_HLP of the held-out inner groups, by block):")
    for block in results[0]:
        every = np.mean([r[block]["every block"] for r in results])
        own = np.mean([r[block]["own block"] for r in results])
        print(
            f"  {block:12s} every block {every:.3f}   own block only {own:.3f}   "
            f"gain {every - own:+.3f}"
        )


if __name__ == "__main__":
    main()
