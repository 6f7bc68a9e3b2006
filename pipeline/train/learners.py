"""The five decision learners (hlp-reference.md §7) and their training recipe.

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
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as Constant
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from pipeline.core import taskspace as ts
from pipeline.core.geometry import BLOCKS
from pipeline.train import sampling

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


def fit_weighted(model: Pipeline | SVC, x: np.ndarray, y: np.ndarray, w: np.ndarray):
    """Fit on the rows with positive weight, each weighing its count of copies."""
    keep = w > 0
    if isinstance(model, Pipeline):
        return model.fit(
            x[keep], y[keep], scaler__sample_weight=w[keep], svc__sample_weight=w[keep]
        )
    return model.fit(x[keep], y[keep], sample_weight=w[keep])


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


@dataclasses.dataclass
class Trained:
    """A chosen model and what its card records."""

    model: object
    scores: list[dict]  # per Monte-Carlo split
    chosen: int
    n_rows: int
    classes: list


def _splits(y, rng, leaky: bool, stratified: bool, n_splits: int):
    counts = sampling.oversample_counts(y, rng) if leaky else None
    for _ in range(n_splits):
        if leaky:
            yield sampling.mc_split(y, counts, rng, stratified=stratified)
        else:
            yield sampling.clean_split(y, rng, stratified=stratified)


def train_binary(x, y, rng, leaky: bool, n_splits: int = 5, max_rows: int | None = None):
    """Cg, Co, Cc (§7.2): oversample, 5 MC splits, §7.2 selection."""
    models, scores = [], []
    for w_train, w_val in _splits(y, rng, leaky, True, n_splits):
        w_train = sampling.subsample(w_train, y, max_rows, rng)
        model = fit_weighted(binary_svm(), x, y, w_train)
        val = w_val > 0
        pred = model.predict(x[val])
        yv, wv = y[val], w_val[val]
        scores.append(
            {
                "total": _weighted_accuracy(pred, yv, wv),
                "positive": _weighted_accuracy(pred[yv == 1], yv[yv == 1], wv[yv == 1]),
                "negative": _weighted_accuracy(pred[yv == 0], yv[yv == 0], wv[yv == 0]),
                "train_rows": int((w_train > 0).sum()),
                "train_weight": float(w_train.sum()),
            }
        )
        models.append(model)
    best = select_best(*([s[k] for s in scores] for k in ("total", "positive", "negative")))
    return Trained(models[best], scores, best, len(y), [0, 1])


def train_direction(x, y, rng, leaky: bool, n_splits: int = 5):
    """Cd (§7.3): every class oversampled to the largest, unstratified MC splits, linear
    one-vs-one SVMs (box 1, no standardisation), best validation accuracy."""
    models, scores = [], []
    for w_train, w_val in _splits(y, rng, leaky, False, n_splits):
        model = fit_weighted(
            SVC(kernel="linear", C=1.0, decision_function_shape="ovo"), x, y, w_train
        )
        val = w_val > 0
        scores.append(
            {
                "total": _weighted_accuracy(model.predict(x[val]), y[val], w_val[val]),
                "train_rows": int((w_train > 0).sum()),
            }
        )
        models.append(model)
    best = int(np.argmax([s["total"] for s in scores]))
    return Trained(models[best], scores, best, len(y), sorted(set(y.tolist())))


class SubsetGPR(RegressorMixin, BaseEstimator):
    """GP regression with MATLAB fitrgp's defaults, approximately (§7.4, Q28).

    Squared-exponential isotropic kernel, constant mean (the training mean), Gaussian noise;
    initial sigma_f = sigma_n = std(y)/sqrt(2) and length scale = mean std of the inputs;
    hyper-parameters by maximum marginal likelihood on a random active set of `active_set`
    rows ('sd'), then predictions from all training rows with those hyper-parameters
    ('exact' prediction).
    """

    def __init__(self, active_set: int = 1000, random_state: int | None = None):
        self.active_set = active_set
        self.random_state = random_state

    def fit(self, x, y):
        x, y = np.asarray(x, float), np.asarray(y, float)
        rng = np.random.default_rng(self.random_state)
        self.offset_ = float(y.mean())
        sigma = max(float(y.std()) / np.sqrt(2), 1e-6)
        length = max(float(x.std(axis=0).mean()), 1e-3)
        kernel = Constant(sigma**2, (1e-6, 1e3)) * RBF(length, (1e-3, 1e3)) + WhiteKernel(
            sigma**2, (1e-9, 1e1)
        )
        subset = rng.choice(len(y), min(self.active_set, len(y)), replace=False)
        search = GaussianProcessRegressor(kernel, normalize_y=False, n_restarts_optimizer=0)
        search.fit(x[subset], y[subset] - self.offset_)
        gp = GaussianProcessRegressor(search.kernel_, optimizer=None, normalize_y=False)
        gp.fit(x, y - self.offset_)
        self.kernel_ = search.kernel_
        # The posterior mean is constant * exp(-|x - X|^2 / (2 l^2)) @ alpha + offset (the
        # white-noise term does not covary with new points); kept as arrays so that a
        # prediction is one matrix product.
        self.x_train_ = gp.X_train_
        self.alpha_ = gp.alpha_.ravel()
        self.constant_ = float(search.kernel_.k1.k1.constant_value)
        self.length_ = float(search.kernel_.k1.k2.length_scale)
        return self

    def __getstate__(self):  # the cached |X|^2 is not saved
        return {k: v for k, v in self.__dict__.items() if k != "_sq"}

    def predict(self, x):
        x = np.atleast_2d(np.asarray(x, float))
        if getattr(self, "_sq", None) is None:  # |X|^2 of the training rows, once per model
            self._sq = np.einsum("ij,ij->i", self.x_train_, self.x_train_)
        finite = np.isfinite(x).all(axis=1)
        xf = x[finite]
        d2 = np.empty((len(x), len(self._sq)))
        # |x - X|^2 = |x|^2 + |X|^2 - 2 x.X: one matrix product; a row with an infinite or
        # NaN feature (the reference's Q-quirks) is measured directly, as inf - inf would not be
        d2[finite] = np.maximum(
            np.einsum("ij,ij->i", xf, xf)[:, None] + self._sq[None, :] - 2 * xf @ self.x_train_.T,
            0.0,
        )
        d2[~finite] = ((x[~finite, None, :] - self.x_train_[None, :, :]) ** 2).sum(axis=2)
        k = np.exp(-0.5 * d2 / self.length_**2)
        return self.constant_ * k @ self.alpha_ + self.offset_


def train_arm(x, y, rng, n_splits: int = 5, active_set: int = 1000):
    """Ra (§7.4), one angle: 5 random 80/20 splits, best validation RMSE (NaNs dropped)."""
    models, scores = [], []
    for _ in range(n_splits):
        train = np.zeros(len(y), bool)
        train[rng.choice(len(y), int(np.round(0.8 * len(y))), replace=False)] = True
        model = SubsetGPR(active_set, int(rng.integers(2**31))).fit(x[train], y[train])
        pred = model.predict(x[~train])
        ok = np.isfinite(pred)
        rmse = float(np.sqrt(np.mean((pred[ok] - y[~train][ok]) ** 2)))
        scores.append({"rmse": rmse, "kernel": str(model.kernel_)})
        models.append(model)
    best = int(np.argmin([s["rmse"] for s in scores]))
    return Trained(models[best], scores, best, len(y), [])
