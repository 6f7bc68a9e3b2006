"""The learned path selector: which of the planner's candidate paths a person takes.

Its training data never meet a participant through models that saw them. A fold's
training participants are split into `inner_groups` groups; for each group the five
learners are trained on the other groups (the train stage's recipe, `inner_mc_splits`
validation splits) and plan that group's demos. Every candidate path of every plan is a
row: its features (`core.selection.FEATURES`) and its s_HLP against the person (the paper's
element definition). The selector regresses that s_HLP (standardised features and their
pairwise products, ridge) and the planner takes the candidate it scores highest.

Validation, on the training participants only: each inner group's choices by a selector
fitted on the other groups' rows, against the least-collision rule, the highest Cc score
and the first candidate on the same plans.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.linear_model import Ridge
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import PolynomialFeatures, StandardScaler

from pipeline.core import selection
from pipeline.params import SelectParams
from pipeline.train import store

FEATURES = selection.FEATURES
FILE = "selector.skops"


def model(alpha: float) -> Pipeline:
    return make_pipeline(
        StandardScaler(),
        PolynomialFeatures(2, include_bias=False),
        StandardScaler(),
        Ridge(alpha=alpha),
    )


class LearnedSelector:
    """A fold's selector file, its card checked (learner, mode, features) before loading.

    `score` evaluates the fitted pipeline with plain numpy (scikit-learn's input checks cost
    about 1.5 ms a call, a third of the planner's budget); a test holds it to `predict`.
    """

    def __init__(self, folder: str | Path, mode: str | None = None):
        path = Path(folder) / FILE
        store.check_card(path, "selector", FEATURES, mode)
        self._model = store.load(path)
        first, poly, second, ridge = (step for _, step in self._model.steps)
        self._first = (first.mean_, first.scale_)
        # Each output of PolynomialFeatures(2) is z[a] * z[b]; index -1 is a column of ones.
        factors = [np.repeat(np.arange(len(p)), p).tolist() for p in poly.powers_]
        pairs = np.array([f + [-1] * (2 - len(f)) for f in factors])
        self._a, self._b = pairs[:, 0], pairs[:, 1]
        self._second = (second.mean_, second.scale_)
        self._ridge = (np.ravel(ridge.coef_), float(np.ravel(ridge.intercept_)[0]))

    def score(self, features: np.ndarray) -> np.ndarray:
        z = (np.atleast_2d(np.asarray(features, float)) - self._first[0]) / self._first[1]
        z = np.hstack([z, np.ones((len(z), 1))])
        terms = z[:, self._a] * z[:, self._b]
        terms = (terms - self._second[0]) / self._second[1]
        return terms @ self._ridge[0] + self._ridge[1]


def inner_groups(participants: list[str], groups: int, seed: int, fold: int) -> list[list[str]]:
    """The fold's training participants in `groups` disjoint groups (seeded shuffle)."""
    rng = np.random.default_rng([seed, fold])
    people = list(np.array(sorted(participants))[rng.permutation(len(participants))])
    return [sorted(str(p) for p in g) for g in np.array_split(people, groups) if len(g)]


def held_out(groups: list[list[str]]):
    """(index, the group held out, the other groups' participants) for each inner group."""
    for g, held in enumerate(groups):
        yield g, held, sorted(p for other in groups if other is not held for p in other)


def fit(rows: pd.DataFrame, alpha: float) -> Pipeline:
    m = model(alpha)
    m.fit(rows[list(FEATURES)].to_numpy(float), rows["s_hlp"].to_numpy(float))
    return m


def chosen_s_hlp(rows: pd.DataFrame, scores: np.ndarray) -> float:
    """Mean over trials of the s_HLP of the candidate with the highest `scores` (ties to the
    least collision, as `selection.choose`)."""
    df = rows.assign(_score=scores, _neg_collision=-rows["collision"])
    best = df.sort_values(
        ["participant", "trial", "_score", "_neg_collision"], ascending=[True, True, False, False]
    ).drop_duplicates(["participant", "trial"])
    return float(best["s_hlp"].mean())


def validate(rows: pd.DataFrame, alpha: float) -> dict:
    """Each inner group chosen by a selector fitted on the other groups, and the rules."""
    learned = np.zeros(len(rows))
    for g in sorted(rows["group"].unique()):
        mine = (rows["group"] == g).to_numpy()
        learned[mine] = fit(rows[~mine], alpha).predict(rows.loc[mine, list(FEATURES)].to_numpy())
    trials = rows.drop_duplicates(["participant", "trial"])
    return {
        "trials": len(trials),
        "candidates_per_trial": len(rows) / max(1, len(trials)),
        "s_hlp_learned": chosen_s_hlp(rows, learned),
        "s_hlp_least_collision": chosen_s_hlp(rows, -rows["collision"].to_numpy()),
        "s_hlp_highest_cc": chosen_s_hlp(rows, rows["path_score"].to_numpy()),
        "s_hlp_first_candidate": chosen_s_hlp(rows, -rows["candidate"].to_numpy(float)),
        "s_hlp_oracle": chosen_s_hlp(rows, rows["s_hlp"].to_numpy()),
    }


def save(rows: pd.DataFrame, out: Path, mode: str, fold: int, groups, params: SelectParams):
    """Fit on every inner group's rows; write the selector and its card; return the card."""
    card = {
        "learner": "selector",
        "mode": mode,
        "fold": fold,
        "features": list(FEATURES),
        "target": "s_HLP of the candidate against the person (paper's element definition)",
        "model": "StandardScaler, PolynomialFeatures(2), StandardScaler, "
        f"Ridge(alpha={params.alpha})",
        "inner_groups": groups,
        "training_participants": sorted(p for g in groups for p in g),
        "rows": len(rows),
        "validation": validate(rows, params.alpha),
        "seed": params.seed,
    }
    store.save(fit(rows, params.alpha), out / FILE, card)
    return card
