"""The learned path selector: which element of each row a person takes.

Its training data never meet a participant through models that saw them. A fold's
training participants are split into `inner_groups` groups; for each group the five
learners are trained on the other groups (the train stage's recipe, `inner_mc_splits`
validation splits) and plan that group's demos. Every element of every row of every plan is
a training row (`ELEMENTS`): its features (`core.selection.FEATURES`) and its agreement with
the person, D_n (D_n + E_n) / 2 (the paper's element definition), so that a path's mean over
its rows is its s_HLP. The paper's candidate paths of each plan are kept beside them
(`PAPER_PATHS`, with their arm collision). The selector regresses the agreement; the planner
takes each row's best element (or the paper's candidate whose rows it rates highest).

The paths chosen among, the features, the model family and its penalty are chosen per fold
from `options`, by leaving each inner group out in turn (fitted on the other groups' rows,
scored by the s_HLP of what it picks for the held-out group): the fold's test participants
are never read. The card records every option's score, the choice and the training
participants.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
from sklearn.ensemble import HistGradientBoostingRegressor
from sklearn.linear_model import Ridge
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import PolynomialFeatures, StandardScaler

from pipeline import store
from pipeline.core import selection
from pipeline.errors import HlpError
from pipeline.params import SelectParams

FEATURES = selection.FEATURES
FILE = "selector.skops"
ELEMENTS = "candidates.parquet"  # per (participant, trial, row, element): features, agreement
PAPER_PATHS = "paper_paths.parquet"  # per (participant, trial, path, row): element, collision
TRIAL = ["participant", "trial"]
# The learners' view of a path (what the planner's own scores say) and every feature (the
# geometry of the row against the start-target line, the hand's travel, too).
FEATURE_SETS = {
    "learners": (
        "object",
        "score",
        "accepted",
        "best_gap",
        "best_object",
        "margin",
        "width",
        "first",
        "last",
    ),
    "all": FEATURES,
}


@dataclasses.dataclass(frozen=True)
class Option:
    """One candidate recipe: the paths chosen among, a feature set, a model family and its
    setting."""

    features: str  # a FEATURE_SETS key
    family: str  # ridge | boosted
    alpha: float = 0.0  # ridge penalty
    candidates: str = "paper"  # paper (the paper's candidates) | all (every combination)

    @property
    def name(self) -> str:
        setting = f"(alpha={self.alpha:g})" if self.family == "ridge" else ""
        return f"{self.family}{setting} on {self.features}, {self.candidates} paths"

    @property
    def wide(self) -> bool:
        return self.candidates == "all"

    def model(self) -> Pipeline | HistGradientBoostingRegressor:
        if self.family == "ridge":
            return make_pipeline(
                StandardScaler(),
                PolynomialFeatures(2, include_bias=False),
                StandardScaler(),
                Ridge(alpha=self.alpha),
            )
        return HistGradientBoostingRegressor(
            max_iter=200,
            learning_rate=0.05,
            max_leaf_nodes=15,
            min_samples_leaf=40,
            l2_regularization=1.0,
            random_state=0,
        )

    def columns(self) -> list[str]:
        return list(FEATURE_SETS[self.features])


def options(alphas) -> list[Option]:
    """Every recipe the stage chooses among, simplest first (ties keep the first)."""
    out = []
    for candidates in ("paper", "all"):
        for f in FEATURE_SETS:
            out += [Option(f, "ridge", float(a), candidates) for a in alphas]
            out.append(Option(f, "boosted", candidates=candidates))
    return out


def option_of(card: dict) -> Option:
    c = card["choice"]
    return Option(c["features"], c["family"], float(c.get("alpha", 0.0)), c["candidates"])


@dataclasses.dataclass(frozen=True)
class TreeScorer:
    """A fitted HistGradientBoostingRegressor's prediction in plain numpy: every tree walked
    for every row at once, level by level, its nodes numbered across trees (scikit-learn's
    own costs milliseconds a call, the planner's whole budget). Features have no missing
    values. A test holds it to `predict`."""

    feature: np.ndarray  # (nodes,) split feature of each node of every tree
    threshold: np.ndarray  # (nodes,) go left where x <= threshold
    left: np.ndarray  # (nodes,) child node numbers (a leaf points at itself)
    right: np.ndarray
    value: np.ndarray  # (nodes,) a leaf's value
    roots: np.ndarray  # (trees,) each tree's first node
    baseline: float
    depth: int

    @classmethod
    def of(cls, model: HistGradientBoostingRegressor) -> TreeScorer:
        trees = [p[0].nodes for p in model._predictors]
        roots = np.cumsum([0] + [len(t) for t in trees[:-1]])
        nodes = np.concatenate(trees)
        offset = np.repeat(roots, [len(t) for t in trees])
        own = np.arange(len(nodes))
        leaf = nodes["is_leaf"].astype(bool)
        return cls(
            feature=nodes["feature_idx"].astype(np.intp),
            threshold=nodes["num_threshold"].astype(float),
            left=np.where(leaf, own, nodes["left"] + offset).astype(np.intp),
            right=np.where(leaf, own, nodes["right"] + offset).astype(np.intp),
            value=nodes["value"].astype(float),
            roots=roots.astype(np.intp),
            baseline=float(np.ravel(model._baseline_prediction)[0]),
            depth=int(nodes["depth"].max()),
        )

    def __call__(self, x: np.ndarray) -> np.ndarray:
        n, width = len(x), x.shape[1]
        flat = np.ascontiguousarray(x, float).ravel()
        base = (np.arange(n) * width)[None, :]
        node = np.broadcast_to(self.roots[:, None], (len(self.roots), n)).copy()
        for _ in range(self.depth):
            go_left = flat[base + self.feature[node]] <= self.threshold[node]
            node = np.where(go_left, self.left[node], self.right[node])
        return self.value[node].sum(axis=0) + self.baseline


class LearnedSelector:
    """A fold's selector file, its card checked (learner, mode, features) before loading.

    `score` evaluates the fitted model with plain numpy (`TreeScorer`; a ridge pipeline as
    matrix products): scikit-learn's input checks and thread pool cost milliseconds a call,
    the planner's budget; a test holds both to `predict`.
    """

    def __init__(
        self,
        folder: str | Path,
        mode: str | None = None,
        fold: int | None = None,
        unseen: tuple[str, ...] | list[str] = (),
    ):
        path = Path(folder) / FILE
        if not path.is_file():
            raise HlpError(f"selector folder {folder} holds no {FILE}; run `hlp select` first")
        card = store.check_card(path, "selector", FEATURES, mode, fold, unseen)
        self.path = path
        self.trained = {k: card.get(k) for k in ("mode", "fold", "training_participants")}
        self.option = option_of(card)
        self.wide = self.option.wide
        self._columns = [FEATURES.index(c) for c in self.option.columns()]
        self._model = store.load(path)
        self._ridge = None
        self._trees = TreeScorer.of(self._model) if self.option.family == "boosted" else None
        if self.option.family == "ridge":
            first, poly, second, ridge = (step for _, step in self._model.steps)
            # Each output of PolynomialFeatures(2) is z[a] * z[b]; index -1 is a column of 1.
            factors = [np.repeat(np.arange(len(p)), p).tolist() for p in poly.powers_]
            pairs = np.array([f + [-1] * (2 - len(f)) for f in factors])
            self._ridge = (
                (first.mean_, first.scale_),
                (pairs[:, 0], pairs[:, 1]),
                (second.mean_, second.scale_),
                (np.ravel(ridge.coef_), float(np.ravel(ridge.intercept_)[0])),
            )

    def check_pairs_with(self, models) -> None:
        """HlpError unless this selector was chosen for the fold the `models` (TrainedModels)
        were trained for: the same mode, fold and training participants."""
        for key, value in self.trained.items():
            if models.trained.get(key) != value:
                raise HlpError(
                    f"{self.path} was chosen for {key} {value!r}, but the models in "
                    f"{models.folder} were trained for {models.trained.get(key)!r}; "
                    "give one fold's models and that fold's selector"
                )

    def predict_rows(self, x: np.ndarray) -> np.ndarray:
        """(k,) the predicted agreement of k rows of features (k, len(FEATURES))."""
        x = np.atleast_2d(np.asarray(x, float))[:, self._columns]
        if self._trees is not None:
            return self._trees(x)
        (m1, s1), (a, b), (m2, s2), (coef, intercept) = self._ridge
        z = np.hstack([(x - m1) / s1, np.ones((len(x), 1))])
        return ((z[:, a] * z[:, b] - m2) / s2) @ coef + intercept

    def score(self, features: np.ndarray) -> np.ndarray:
        return self.predict_rows(features)


def inner_groups(participants: list[str], groups: int, seed: int, fold: int) -> list[list[str]]:
    """The fold's training participants in `groups` disjoint groups (seeded shuffle)."""
    rng = np.random.default_rng([seed, fold])
    people = list(np.array(sorted(participants))[rng.permutation(len(participants))])
    return [sorted(str(p) for p in g) for g in np.array_split(people, groups) if len(g)]


def held_out(groups: list[list[str]]):
    """(index, the group held out, the other groups' participants) for each inner group."""
    for g, held in enumerate(groups):
        yield g, held, sorted(p for other in groups if other is not held for p in other)


def fit(elements: pd.DataFrame, option: Option):
    """The option's model fitted on element rows (the paper's candidates' elements only,
    if it chooses among them)."""
    rows = elements if option.wide else elements[elements["paper"]]
    m = option.model()
    m.fit(rows[option.columns()].to_numpy(float), rows["agreement"].to_numpy(float))
    return m


def _per_trial(values: pd.DataFrame, column: str) -> pd.Series:
    return values.groupby(TRIAL, sort=False)[column].mean()


def best_elements(elements: pd.DataFrame, scores: np.ndarray) -> float:
    """Mean over trials of the s_HLP of each row's highest-scored element (the first on
    ties, as `selection.choose`)."""
    df = elements[[*TRIAL, "row", "element", "agreement"]].assign(_score=np.round(scores, 12))
    best = df.sort_values([*TRIAL, "row", "_score", "element"], ascending=[True, True, True,
                          False, True]).drop_duplicates([*TRIAL, "row"])  # fmt: skip
    return float(_per_trial(best, "agreement").mean())


def best_paper_path(elements: pd.DataFrame, paths: pd.DataFrame, scores: np.ndarray) -> float:
    """Mean over trials of the s_HLP of the paper's candidate whose rows `scores` (one per
    element row) rate highest in sum (the first path on ties)."""
    keys = [*TRIAL, "row", "element"]
    scored = paths.merge(elements[[*keys, "agreement"]].assign(_score=scores), on=keys, how="left")
    per_path = scored.groupby([*TRIAL, "path"], sort=False).agg(
        _score=("_score", "sum"), s_hlp=("agreement", "mean")
    )
    per_path["_score"] = per_path["_score"].round(12)
    best = per_path.reset_index().sort_values(
        [*TRIAL, "_score", "path"], ascending=[True, True, False, True]
    )
    return float(best.drop_duplicates(TRIAL)["s_hlp"].mean())


def chosen_s_hlp(elements, paths, option: Option, scores: np.ndarray) -> float:
    """The s_HLP of what `option` picks with element `scores`."""
    if option.wide:
        return best_elements(elements, scores)
    return best_paper_path(elements, paths, scores)


def cross_validate(elements: pd.DataFrame, paths: pd.DataFrame, option: Option) -> float:
    """The s_HLP of what `option` picks for each inner group, fitted on the others."""
    predicted = np.zeros(len(elements))
    x = elements[option.columns()].to_numpy(float)
    for g in sorted(elements["group"].unique()):
        mine = (elements["group"] == g).to_numpy()
        predicted[mine] = fit(elements[~mine], option).predict(x[mine])
    return chosen_s_hlp(elements, paths, option, predicted)


def rules(elements: pd.DataFrame, paths: pd.DataFrame) -> dict:
    """The fixed rules on the same inner-group plans: the paper's (least collision), the
    first of its candidates and the straight-line rule, and the oracles (not rules: the best
    for the person of the paper's candidates, and of every element of every row)."""
    keys = [*TRIAL, "row", "element"]
    per_path = (
        paths.merge(elements[[*keys, "agreement"]], on=keys)
        .groupby([*TRIAL, "path"], sort=False)
        .agg(collision=("collision", "first"), s_hlp=("agreement", "mean"))
        .reset_index()
    )

    def pick(order, ascending) -> float:
        best = per_path.sort_values([*TRIAL, *order], ascending=[True, True, *ascending])
        return float(best.drop_duplicates(TRIAL)["s_hlp"].mean())

    return {
        "least_collision": pick(["collision", "path"], [True, True]),
        "first_candidate": pick(["path"], [True]),
        "line": best_elements(elements, elements["line"].to_numpy(float)),
        "oracle": pick(["s_hlp", "path"], [False, True]),
        "oracle_every_path": best_elements(elements, elements["agreement"].to_numpy()),
    }


def choose(elements: pd.DataFrame, paths: pd.DataFrame, params: SelectParams):
    """The option with the best inner-group s_HLP, and every option's score."""
    if elements["group"].nunique() < 2:
        raise HlpError("the selector needs candidates of at least two inner groups")
    scores = {o.name: cross_validate(elements, paths, o) for o in options(params.alphas)}
    best = max(options(params.alphas), key=lambda o: scores[o.name])  # first on ties
    return best, scores


def save(folder: Path, mode: str, fold: int, groups, params: SelectParams) -> dict:
    """Choose the recipe on the folder's training rows, fit it on every inner group's rows,
    write the selector and its card; return the card."""
    elements = pd.read_parquet(folder / ELEMENTS)
    paths = pd.read_parquet(folder / PAPER_PATHS)
    option, scores = choose(elements, paths, params)
    trials = elements.drop_duplicates(TRIAL)
    card = {
        "learner": "selector",
        "mode": mode,
        "fold": fold,
        "features": list(FEATURES),
        "target": "each element's agreement with the person, D_n (D_n + E_n) / 2 (paper's "
        "element definition); a path scores the mean over its rows",
        "choice": {
            "name": option.name,
            "features": option.features,
            "family": option.family,
            **({"alpha": option.alpha} if option.family == "ridge" else {}),
            "candidates": option.candidates,
            "columns": option.columns(),
        },
        "inner_groups": groups,
        "training_participants": sorted(p for g in groups for p in g),
        "rows": len(elements),
        "validation": {
            "trials": len(trials),
            "paper_candidates_per_trial": paths[[*TRIAL, "path"]].drop_duplicates().shape[0]
            / max(1, len(trials)),
            "s_hlp_chosen": scores[option.name],
            "s_hlp_by_option": scores,
            **{f"s_hlp_{k}": v for k, v in rules(elements, paths).items()},
        },
        "seed": params.seed,
        "inputs": store.input_hashes([folder / ELEMENTS, folder / PAPER_PATHS]),
    }
    store.save(fit(elements, option), folder / FILE, card)
    return card
