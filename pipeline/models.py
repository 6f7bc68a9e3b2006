"""The trained scikit-learn models of one mode and fold, as the planner's `Models`."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import sklearn

from pipeline import store
from pipeline.errors import HlpError
from pipeline.learning import learners as L
from pipeline.learning.learners import MODELS

FAR_TOL = 1e-6  # |score - intercept| below which an RBF SVM answers from no data


@dataclasses.dataclass(frozen=True)
class RbfScorer:
    """The decision function of a fitted scaler + binary RBF SVC pipeline as one matrix
    product: intercept + dual_coef @ exp(-gamma |x_s - sv|^2), x_s = (x - mean) / scale.
    scikit-learn's own (libsvm, one sample at a time) takes ~3 ms for a scene's elements;
    this ~0.1 ms. tests/test_planner.py checks it equals `decision_function`."""

    mean: np.ndarray
    scale: np.ndarray
    support: np.ndarray  # (n_sv, d) support vectors (scaled)
    support_sq: np.ndarray  # (n_sv,) their squared norms
    dual: np.ndarray  # (n_sv,)
    intercept: float
    gamma: float

    @classmethod
    def of(cls, model) -> RbfScorer:
        scaler, svc = model[0], model[-1]
        sv = np.asarray(svc.support_vectors_, float)
        return cls(
            mean=np.asarray(scaler.mean_, float),
            scale=np.asarray(scaler.scale_, float),
            support=sv,
            support_sq=np.einsum("ij,ij->i", sv, sv),
            dual=np.asarray(svc.dual_coef_[0], float),
            intercept=float(svc.intercept_[0]),
            gamma=float(svc._gamma),
        )

    def __call__(self, x: np.ndarray) -> np.ndarray:
        xs = (x - self.mean) / self.scale
        d2 = (
            np.einsum("ij,ij->i", xs, xs)[:, None]
            + self.support_sq[None, :]
            - 2 * xs @ self.support.T
        )
        return np.exp(-self.gamma * np.maximum(d2, 0.0)) @ self.dual + self.intercept


class TrainedModels:
    """Loads the six model files of a fold folder and answers the planner's questions.

    Each file must hold the learner its name says, trained on the features the planner
    computes (and in `mode` and for `fold`, if given, on none of the `unseen`
    participants), with the bytes its card was written for: the card is checked before
    the model is loaded (store.check_card). The six must come from one training (one mode,
    fold, seed, participants and input tables); with `inputs` (the segment stage's folder of
    the mode) those tables must still be the ones there.
    """

    def __init__(
        self,
        folder: str | Path,
        mode: str | None = None,
        fold: int | None = None,
        unseen: tuple[str, ...] | list[str] = (),
        inputs: str | Path | None = None,
    ):
        folder = Path(folder)
        if not folder.is_dir():
            raise HlpError(f"models folder {folder} does not exist; run `hlp train` first")
        self.folder = folder
        self._directions: dict[bytes, str] = {}
        self._arms: dict[bytes, tuple[float, float]] = {}
        self._rbf: dict[str, RbfScorer] = {}
        cards = {}
        for name in MODELS:
            path = folder / f"{name}.skops"
            features = L.FEATURES["arm" if name.startswith("arm_") else name]
            cards[path] = store.check_card(path, name, features, mode, fold, unseen)
        self.trained = _one_training(folder, cards)
        if inputs is not None:
            store.check_inputs(cards, Path(inputs))
        self._m = {name: store.load(folder / f"{name}.skops") for name in MODELS}

    def _binary(self, name: str, features: np.ndarray):
        if len(features) == 0:  # a row without obstacles, a scene without gaps
            return np.zeros(0, int), np.zeros(0)
        if name not in self._rbf:
            self._rbf[name] = RbfScorer.of(self._m[name])
        scores = self._rbf[name](np.asarray(features, float))
        return (scores > 0).astype(int), scores

    def far(self, name: str, scores: np.ndarray) -> np.ndarray:
        """(k,) bool: which `scores` of the learner `name` come from so far from its training
        data that its RBF SVM answers with its constant (every kernel term underflows: the
        score equals the intercept within FAR_TOL)."""
        intercept = float(self._m[name][-1].intercept_[0])
        return np.abs(np.asarray(scores, float) - intercept) < FAR_TOL

    def gaps(self, features):
        return self._binary("gap", features)

    def objects(self, features):
        return self._binary("object", features)

    def paths(self, features):
        return self._binary("path", features)

    def direction(self, free, hand_dir, target_dir) -> str:
        return self.direction_batch([(free, hand_dir, target_dir)])[0]

    def direction_batch(self, queries) -> list[str]:
        """Cd's block of every (free, hand_dir, target_dir), new ones in one call (libsvm
        predicts each row on its own: the same answers as one row at a time). An obstacle
        is asked again by every candidate path through it: answers are kept."""
        x = np.array([np.hstack([f, L.one_hot([h])[0], L.one_hot([t])[0]]) for f, h, t in queries])

        def predict(rows):
            with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
                return [str(a) for a in self._m["direction"].predict(rows)]

        return _kept_answers(self._directions, x, predict)

    def arm(self, config, dist, direction) -> np.ndarray:
        return self.arm_batch(np.atleast_2d(config), np.atleast_2d(dist), [direction])[0]

    def arm_batch(self, configs, dists, directions) -> np.ndarray:
        """Ra's next (theta_sh, theta_el) of k segments: (k, 2). Each row is predicted on its
        own (the GP's one-row path): a batched matrix product rounds differently in the last
        bits, and the arm collision's line sampling is discontinuous at rectangle edges, so
        it would change the paper rule's choices (the reference mode must not move). A row
        asked again (a segment shared by candidate paths, a scene planned by both
        selections: a third of the rows) takes its kept answer, the same numbers."""
        x = np.hstack([configs, dists, L.one_hot(directions)])
        sh, el = self._m["arm_sh"], self._m["arm_el"]

        def predict(rows):
            return [(sh.predict(r)[0], el.predict(r)[0]) for r in rows[:, None, :]]

        return np.array(_kept_answers(self._arms, x, predict))


SAME_TRAINING = ("mode", "fold", "seed", "training_participants", "inputs")


def _one_training(folder: Path, cards: dict[Path, dict]) -> dict:
    """What the cards of a fold folder share (SAME_TRAINING), or HlpError naming the
    first key on which two of them differ (learners of two folds or runs mixed)."""
    first_path, first = next(iter(cards.items()))
    for path, c in cards.items():
        for key in SAME_TRAINING:
            if c.get(key) != first.get(key):
                raise HlpError(
                    f"models folder {folder} mixes two trainings: {path.name} has {key} "
                    f"{_short(c.get(key))}, {first_path.name} {_short(first.get(key))}; "
                    "retrain with `hlp train`, or restore the folder whole"
                )
    return {key: first.get(key) for key in SAME_TRAINING}


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _kept_answers(kept: dict, x: np.ndarray, predict) -> list:
    """The answer to every row of `x`: kept ones from `kept` (keyed by the row's bytes), the
    distinct new rows answered by one `predict(rows)` call (a list, a row's answer each) and
    kept."""
    first: dict[bytes, int] = {}
    keys = [row.tobytes() for row in x]
    for i, key in enumerate(keys):
        if key not in kept:
            first.setdefault(key, i)
    if first:
        kept.update(zip(first, predict(x[list(first.values())]), strict=True))
    return [kept[k] for k in keys]
