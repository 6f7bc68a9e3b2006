"""Choosing among the planner's candidate paths: the features a learned selector ranks them
by, and the choice.

The paper's planner keeps the candidate paths Cc accepts and takes the one with the least
arm collision (§8 step 4). A learned selector instead scores each candidate from what the
planner knows of it (its elements' kinds, the learners' scores, Cc's score, the arm
collision, where its elements lie) and takes the best; it is trained on which candidates
people took (`pipeline/select`). Pure numpy.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

FEATURES = (
    "object_1",  # row 1's element is an obstacle (1) or a gap (0)
    "object_2",
    "score_1",  # Cg's (gap) or Co's (obstacle) SVM score of row 1's element
    "score_2",
    "score_gap_1",  # the best Cg score of row 1's gaps (what going through would be)
    "score_gap_2",
    "score_object_1",  # the best Co score of row 1's obstacles
    "score_object_2",
    "path_score",  # Cc's score of the element pair
    "collision",  # the path's estimated arm collision
    "collision_over_min",  # minus the least collision among the candidates
    "candidates",  # how many candidate paths the planner compared
    "offset_1",  # |x of the element's centre - x of the start| [m]
    "offset_2",
    "width_1",  # the element's width [m]
    "width_2",
)


class Selector(Protocol):
    def score(self, features: np.ndarray) -> np.ndarray:
        """(n,) a score per candidate path of features (n, len(FEATURES)); higher is better."""


def _best(scores: np.ndarray, rows: np.ndarray, row: int) -> float:
    mine = scores[rows == row]
    return float(mine.max()) if len(mine) else -10.0


def candidate_features(
    pairs,
    gap_scores: np.ndarray,
    obj_scores: np.ndarray,
    gap_row: np.ndarray,
    obstacle_row: np.ndarray,
    path_scores: np.ndarray,
    collisions,
    start_x: float,
) -> np.ndarray:
    """(n, len(FEATURES)) of n candidate paths, each a pair of Elements (row 1, row 2);
    `path_scores` (n,) Cc's score of each pair, `collisions` (n,) their arm collision."""
    collisions = np.asarray(collisions, float)
    context = [
        _best(s, r, row)
        for row in (0, 1)
        for s, r in ((gap_scores, gap_row), (obj_scores, obstacle_row))
    ]
    out = np.zeros((len(pairs), len(FEATURES)))
    for k, (e1, e2) in enumerate(pairs):
        element_scores = [
            obj_scores[e.index] if e.kind == "object" else gap_scores[e.index] for e in (e1, e2)
        ]
        out[k] = [
            e1.kind == "object",
            e2.kind == "object",
            *element_scores,
            context[0],
            context[2],
            context[1],
            context[3],
            path_scores[k],
            collisions[k],
            collisions[k] - collisions.min(),
            len(pairs),
            abs(e1.rect_c[0] - start_x),
            abs(e2.rect_c[0] - start_x),
            e1.rect_c[2],
            e2.rect_c[2],
        ]
    return out


def choose(features: np.ndarray, collisions, selector: Selector | None) -> int:
    """The chosen candidate: the least collision (the paper's rule) without a selector, else
    the selector's best (ties to the least collision)."""
    collisions = np.asarray(collisions, float)
    if selector is None or len(collisions) < 2:
        return int(np.argmin(collisions)) if len(collisions) > 1 else 0
    scores = np.asarray(selector.score(features), float)
    best = np.flatnonzero(scores >= scores.max() - 1e-12)
    return int(best[np.argmin(collisions[best])])
