"""The five decision learners (docs/algorithm.md §7) and their training recipe.

Cg, Co, Cc: Gaussian-kernel SVMs on standardised features (MATLAB KernelScale 0.25, Box 1,
i.e. `SVC(kernel="rbf", gamma=16, C=1)` after a `StandardScaler`), balanced by oversampling,
best of 5 Monte-Carlo validation splits. Cd: one-vs-one linear SVMs on the free fractions and
one-hot approach directions (MATLAB fitcecoc defaults). Ra: one Gaussian-process regressor
per angle (squared-exponential kernel, constant mean, noise; hyper-parameters by maximum
likelihood on a random active set, predictions from every training row).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from pipeline.core import taskspace as ts
from pipeline.core.geometry import BLOCKS
from pipeline.learning import sampling
from pipeline.learning.gp import SubsetGPR

DIRECTIONS = BLOCKS  # the categories of every direction feature, one-hot in this order
FREE_COLUMNS = tuple(f"free_{b}" for b in BLOCKS)
FEATURES = {
    "gap": ts.GAP_FEATURES,
    "object": ts.OBJECT_FEATURES,
    "path": ts.PATH_FEATURES,
    "direction": (
        *FREE_COLUMNS,
        *(f"hand_dir={d}" for d in DIRECTIONS),
        *(f"target_dir={d}" for d in DIRECTIONS),
    ),
    "arm": ("cur_sh", "cur_el", "dist_x", "dist_z", *(f"dir={d}" for d in DIRECTIONS)),
}
# The model files of a fold folder: <name>.skops and its card <name>.json.
MODELS = ("gap", "object", "path", "direction", "arm_sh", "arm_el")
GAMMA = 1 / 0.25**2  # MATLAB KernelScale 0.25 on standardised inputs


def one_hot(values, categories=DIRECTIONS) -> np.ndarray:
    """(n, len(categories)) indicator matrix; an unseen value is all zeros (Q46)."""
    values = np.asarray(values, dtype=object)
    return (values[:, None] == np.asarray(categories, dtype=object)[None, :]).astype(float)


def design(learner: str, table: pd.DataFrame) -> np.ndarray:
    """The feature matrix of an example table, columns as in FEATURES[learner]."""
    if learner in ("gap", "object", "path"):
        return table[list(FEATURES[learner])].to_numpy(dtype=float)
    if learner == "direction":
        return np.hstack(
            [
                table[list(FREE_COLUMNS)].to_numpy(dtype=float),
                one_hot(table["hand_dir"]),
                one_hot(table["target_dir"]),
            ]
        )
    if learner == "arm":
        return np.hstack(
            [
                table[["cur_sh", "cur_el", "dist_x", "dist_z"]].to_numpy(dtype=float),
                one_hot(table["dir"]),
            ]
        )
    raise ValueError(f"unknown learner {learner!r}")


def binary_svm() -> Pipeline:
    return Pipeline(
        [
            ("scaler", StandardScaler()),
            ("svc", SVC(kernel="rbf", gamma=GAMMA, C=1.0, cache_size=500)),
        ]
    )


def merge_duplicates(x: np.ndarray, y: np.ndarray, w: np.ndarray):
    """Rows with positive weight, identical (features, label) rows merged into one that
    weighs their sum: (x, y, w), rows in lexicographic order.

    Exact for an SVM: identical rows have the same slack at the optimum, so k of them with
    box C_i each are one row with box sum(C_i), and the weighted mean and variance of the
    scaler are unchanged. About half of the segmented examples are such repeats (the path
    learner's 4 features especially), and libsvm's time grows faster than its row count.
    """
    keep = w > 0
    x, y, w = x[keep], y[keep], w[keep]
    _, y_code = np.unique(y, return_inverse=True)
    rows, first, inverse = np.unique(
        np.column_stack([x, y_code.reshape(-1).astype(float)]),
        axis=0,
        return_index=True,
        return_inverse=True,
    )
    weight = np.bincount(inverse.reshape(-1), weights=w, minlength=len(rows))
    return x[first], y[first], weight


def fit_weighted(model: Pipeline | SVC, x: np.ndarray, y: np.ndarray, w: np.ndarray):
    """Fit on the rows with positive weight, each weighing its count of copies (repeated
    rows merged, `merge_duplicates`)."""
    x, y, w = merge_duplicates(x, y, w)
    if isinstance(model, Pipeline):
        return model.fit(x, y, scaler__sample_weight=w, svc__sample_weight=w)
    return model.fit(x, y, sample_weight=w)


def predict_distinct(model, x: np.ndarray) -> np.ndarray:
    """`model.predict(x)`, each distinct row predicted once and its answer copied to its
    repeats: the same answers (libsvm predicts every row on its own), in time proportional
    to the distinct rows. About half of a Cc validation split's rows are repeats, and
    predicting them was a third of a Cc fit's time."""
    rows, inverse = np.unique(x, axis=0, return_inverse=True)
    return model.predict(rows)[inverse.reshape(-1)]


def _weighted_accuracy(pred, y, w) -> float:
    return float(np.sum(w * (pred == y)) / np.sum(w)) if np.sum(w) > 0 else float("nan")


def select_best(total, positive, negative) -> int:
    """§7.2 step 5: intersect the top-3 models by total, positive and negative accuracy;
    none: best total; one: it; several: the highest total among them (lowest index on ties)."""
    total, positive, negative = (np.asarray(a, float) for a in (total, positive, negative))

    def top3(a):
        return set(np.argsort(-a, kind="stable")[:3].tolist())

    common = sorted(top3(total) & top3(positive) & top3(negative))
    if not common:
        return int(np.argsort(-total, kind="stable")[0])
    if len(common) == 1:
        return common[0]
    return max(common, key=lambda i: (total[i], -i))


@dataclasses.dataclass(frozen=True)
class Split:
    """One Monte-Carlo validation split of one learner: the unit of the train stage's fan-out.

    `kind` is 'binary' (Cg, Co, Cc), 'direction' (Cd) or 'arm' (one angle of Ra). Binary and
    direction splits weigh rows (copies after balancing); an arm split's weights are 1 for
    its training rows and 0 for its validation rows, and `seed` seeds the GP's active set.
    """

    kind: str
    w_train: np.ndarray
    w_val: np.ndarray
    seed: int | None = None


def draw_splits(
    kind: str, y, rng, leaky: bool, n_splits: int, max_rows: int | None = None
) -> list[Split]:
    """The random draws of one learner's splits, in the order the recipe makes them.

    `max_rows` caps the training rows: a binary split's weighted rows (`sampling.subsample`),
    an arm split's rows (the first `max_rows` of its random 80%, no further draw).
    """
    if kind == "arm":  # §7.4: 5 random 80/20 splits
        out = []
        for _ in range(n_splits):
            picked = rng.choice(len(y), int(np.round(0.8 * len(y))), replace=False)
            train, val = np.zeros(len(y)), np.ones(len(y))
            train[picked[:max_rows]] = 1.0
            val[picked] = 0.0
            out.append(Split(kind, train, val, int(rng.integers(2**31))))
        return out
    stratified = kind == "binary"
    counts = sampling.oversample_counts(y, rng) if leaky else None
    out = []
    for _ in range(n_splits):
        if leaky:
            w_train, w_val = sampling.mc_split(y, counts, rng, stratified=stratified)
        else:
            w_train, w_val = sampling.clean_split(y, rng, stratified=stratified)
        if kind == "binary":
            w_train = sampling.subsample(w_train, y, max_rows, rng)
        out.append(Split(kind, w_train, w_val))
    return out


NOT_VALIDATED = {"validated": False}  # a lone split's scores (each fit gets a copy)


def fit_split(
    x: np.ndarray, y: np.ndarray, split: Split, active_set: int = 1000, validate: bool = True
):
    """Fit one split's model and score it on its validation rows: (model, scores). Without
    `validate` the scores are `NOT_VALIDATED` (for a lone split, nothing to choose between)."""
    val = split.w_val > 0
    if split.kind == "arm":
        train = split.w_train > 0
        model = SubsetGPR(active_set, split.seed).fit(x[train], y[train])
        if not validate:
            return model, dict(NOT_VALIDATED)
        pred = model.predict(x[val])
        ok = np.isfinite(pred)
        rmse = float(np.sqrt(np.mean((pred[ok] - y[val][ok]) ** 2)))
        return model, {"rmse": rmse, "kernel": str(model.kernel_)}
    if split.kind == "direction":  # §7.3: linear one-vs-one SVMs, box 1, not standardised
        model = fit_weighted(
            SVC(kernel="linear", C=1.0, decision_function_shape="ovo"), x, y, split.w_train
        )
        if not validate:
            return model, dict(NOT_VALIDATED)
        total = _weighted_accuracy(predict_distinct(model, x[val]), y[val], split.w_val[val])
        return model, {"total": total, "train_rows": int((split.w_train > 0).sum())}
    model = fit_weighted(binary_svm(), x, y, split.w_train)
    if not validate:
        return model, dict(NOT_VALIDATED)
    pred = predict_distinct(model, x[val])
    yv, wv = y[val], split.w_val[val]
    return model, {
        "total": _weighted_accuracy(pred, yv, wv),
        "positive": _weighted_accuracy(pred[yv == 1], yv[yv == 1], wv[yv == 1]),
        "negative": _weighted_accuracy(pred[yv == 0], yv[yv == 0], wv[yv == 0]),
        "train_rows": int((split.w_train > 0).sum()),
        "train_weight": float(split.w_train.sum()),
    }


def choose(kind: str, scores: list[dict]) -> int:
    """The kept split: §7.2's selection (binary), best accuracy (direction), least
    validation RMSE (arm); a lone split is kept, validated or not."""
    if len(scores) == 1:
        return 0
    if kind == "arm":
        return int(np.argmin([s["rmse"] for s in scores]))
    if kind == "direction":
        return int(np.argmax([s["total"] for s in scores]))
    return select_best(*([s[k] for s in scores] for k in ("total", "positive", "negative")))
