"""Model choice for Cg and Co by GroupKFold over each fold's training participants only.

For each of the 5 folds of models/splits.parquet, the fold's training participants are split
into 3 groups (GroupKFold by participant); every candidate learner is trained on two groups
(the corrected mode's clean recipe: the training part balanced by oversampling weights) and
scored on the third group's rows (accuracy and balanced accuracy). The test participants are
never read. Candidates: the paper's RBF SVM (gamma 16, C 1) and its neighbours on a
gamma x C grid, and histogram gradient boosting. Prints the mean over the 3 x 5 inner
validations per learner and candidate, best first.

    python scripts/learner_choice.py [--segmented data/segmented] [--models models]
        [--mode corrected] [--learners gap object]
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import warnings
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import pyarrow.parquet as pq
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.metrics import balanced_accuracy_score
from sklearn.model_selection import GroupKFold
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from pipeline.learning import learners as L
from pipeline.learning import sampling
from pipeline.splits import fold_participants


def candidates() -> dict:
    out = {}
    for gamma, c in itertools.product((4.0, 16.0, 64.0), (0.3, 1.0, 3.0)):
        out[f"svm gamma={gamma:g} C={c:g}"] = lambda g=gamma, c=c: Pipeline(
            [("scaler", StandardScaler()), ("svc", SVC(kernel="rbf", gamma=g, C=c))]
        )
    out["boosted trees"] = lambda: HistGradientBoostingClassifier(random_state=0)
    return out


def fit(make, x, y, w):
    model = make()
    x, y, w = L.merge_duplicates(x, y, w)
    if isinstance(model, Pipeline):
        return model.fit(x, y, scaler__sample_weight=w, svc__sample_weight=w)
    return model.fit(x, y, sample_weight=w)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segmented", type=Path, default=Path("data/segmented"))
    ap.add_argument("--models", type=Path, default=Path("models"))
    ap.add_argument("--mode", default="corrected")
    ap.add_argument("--learners", nargs="+", default=["gap", "object"])
    args = ap.parse_args()
    splits = pq.read_table(args.models / "splits.parquet")
    folds = sorted(set(splits.column("fold").to_pylist()))
    results: dict = {}
    for learner in args.learners:
        df = pq.read_table(args.segmented / args.mode / f"examples_{learner}.parquet").to_pandas()
        scores: dict = {name: [] for name in candidates()}
        for k in folds:
            train = df[df["participant"].isin(fold_participants(splits, k, "train"))]
            x, y = L.design(learner, train), train["label"].to_numpy()
            groups = train["participant"].to_numpy()
            rng = np.random.default_rng([k, 7])
            for inner, held in GroupKFold(3).split(x, y, groups):
                w = np.zeros(len(y))
                w[inner] = sampling.oversample_counts(y[inner], rng)
                for name, make in candidates().items():
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        pred = fit(make, x, y, w).predict(x[held])
                    scores[name].append(
                        (float((pred == y[held]).mean()), balanced_accuracy_score(y[held], pred))
                    )
        table = {
            name: {
                "accuracy": float(np.mean([a for a, _ in s])),
                "balanced_accuracy": float(np.mean([b for _, b in s])),
                "validations": len(s),
            }
            for name, s in scores.items()
        }
        results[learner] = dict(sorted(table.items(), key=lambda kv: -kv[1]["accuracy"]))
        print(f"{learner} ({args.mode}, inner GroupKFold on the training participants):")
        for name, r in results[learner].items():
            print(
                f"  {name:24s} accuracy {r['accuracy']:.4f}  balanced {r['balanced_accuracy']:.4f}"
            )
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
