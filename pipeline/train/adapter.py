"""The trained scikit-learn models of one mode and fold, as the planner's `Models`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import sklearn

from pipeline.errors import HlpError
from pipeline.train import learners as L
from pipeline.train import store
from pipeline.train.learners import MODELS

FAR_TOL = 1e-6  # |score - intercept| below which an RBF SVM answers from no data


class TrainedModels:
    """Loads the six model files of a fold folder and answers the planner's questions.

    Each file must hold the learner its name says, trained on the features the planner
    computes (and in `mode`, if given): its card is checked before the model is loaded.
    """

    def __init__(self, folder: str | Path, mode: str | None = None):
        folder = Path(folder)
        if not folder.is_dir():
            raise HlpError(f"models folder {folder} does not exist; run `hlp train` first")
        self.folder = folder
        self._m = {}
        for name in MODELS:
            path = folder / f"{name}.skops"
            features = L.FEATURES["arm" if name.startswith("arm_") else name]
            store.check_card(path, name, features, mode)
            self._m[name] = store.load(path)

    def _binary(self, name: str, features: np.ndarray):
        if len(features) == 0:  # a row without obstacles, a scene without gaps
            return np.zeros(0, int), np.zeros(0)
        model = self._m[name]
        # The planner's inputs are finite by construction: skip the per-call input checks.
        with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
            scores = model.decision_function(features)
        return (scores > 0).astype(int), scores

    def far(self, name: str, features: np.ndarray) -> np.ndarray:
        """(k,) bool: rows of `features` so far from the learner's training data that its RBF
        SVM answers with its constant (every kernel term underflows: the score equals the
        intercept within FAR_TOL)."""
        if len(features) == 0:
            return np.zeros(0, bool)
        model = self._m["path" if name == "path" else name]
        with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
            scores = model.decision_function(features)
        intercept = float(model[-1].intercept_[0])
        return np.abs(scores - intercept) < FAR_TOL

    def gaps(self, features):
        return self._binary("gap", features)

    def objects(self, features):
        return self._binary("object", features)

    def paths(self, features):
        return self._binary("path", features)

    def direction(self, free, hand_dir, target_dir) -> str:
        x = np.hstack([free, L.one_hot([hand_dir])[0], L.one_hot([target_dir])[0]])
        with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
            return str(self._m["direction"].predict(x[None, :])[0])

    def arm(self, config, dist, direction) -> np.ndarray:
        x = np.hstack([config, dist, L.one_hot([direction])[0]])[None, :]
        return np.array([self._m["arm_sh"].predict(x)[0], self._m["arm_el"].predict(x)[0]])
