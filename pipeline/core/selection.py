"""Choosing among the planner's candidate paths: what a learned selector knows of each, and
the choice.

The paper's planner keeps the candidate paths Cc accepts and takes the one with the least
arm collision (§8 step 5). A learned selector instead scores each candidate from what the
planner knows of it and takes the best; it is trained on which candidates people took
(`pipeline/select`). It chooses among the same candidates or among every combination of the
rows' elements (`wide`), the learners' scores being among what it knows.


A path is described row by row, so that one selector serves two rows and N: each row's
element, what it is (kind, the learners' scores and features of it) and where it lies
against the start-target line. s_HLP is a mean over rows of each row's agreement, so a
selector predicts each element's agreement with the person, D_n (D_n + E_n) / 2, and a path
scores the mean over its rows: over every combination the best path is each row's best
element. Features of the path itself (Cc's scores of its pairs, the hand's travel, the
share of rows that move an obstacle) were measured and dropped: they changed the inner
groups' s_HLP by less than 0.001 (docs/decisions.md). Pure numpy.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from pipeline.core import rows as rw

NO_SCORE = -10.0  # the best score of a kind a row does not have
ELEMENT_FEATURES = (  # of a row's element, whatever path it is on
    "object",  # the row's element is an obstacle (1) or a gap (0)
    "score",  # its learner's SVM score (Cg for a gap, Co for an obstacle)
    "accepted",  # its learner accepted it (raw label)
    "best_gap",  # the best Cg score among the row's gaps
    "best_object",  # the best Co score among the row's obstacles
    "margin",  # its score minus the best of its kind in the row
    "detour",  # [m] how far the hand leaves the start-target line to use it
    "width",  # [m] its extent along the row
    "offset",  # [m] its centre's signed offset from the start-target line (+: to the right)
    "rank",  # its rank among the row's elements of its kind by distance to the line (0: nearest)
    "free",  # an obstacle's mean free fraction around it (Co's feature); 0 for a gap
    "d_start",  # the learners' own features of it (Cg's for a gap, Co's for an obstacle):
    "d_target",  # distances to the start and the target over the table's diagonal,
    "size",  # its size over the diagonal,
    "theta_start",  # the angles from the start and from the target [rad],
    "theta_target",
    "target_overlap",  # an obstacle's lateral overlap with the target (0 for a gap)
    "line",  # it is the straight-line rule's choice for the row
    "line_blocked",  # an obstacle of the row lies on the start-target line
    "line_room",  # [m] width of the gap the line passes through (0 where it is blocked)
    "widest_gap",  # [m] the row's widest gap
    "row_gaps",  # the row's open gaps
    "row_obstacles",  # the row's obstacles
    "first",  # the row is the first from the start
    "last",  # the row is the last before the target
    "depth",  # the row's distance from the start over the start-target distance
)
FEATURES = ELEMENT_FEATURES


class Selector(Protocol):
    wide: bool  # chooses among every combination of the rows' elements

    def score(self, features: np.ndarray) -> np.ndarray:
        """(k,) the predicted agreement with a person of k elements' features (k,
        len(FEATURES)); higher is better."""


def element_features(model: rw.RowModel, learned, row: int, elements) -> np.ndarray:
    """(len(elements), len(ELEMENT_FEATURES)) of a row's candidate Elements."""
    gaps, obstacles = rw.row_elements(model, row)
    gap_iv, obstacle_iv = model.gap_intervals(), model.obstacle_intervals()
    blocked = bool(len(obstacles)) and bool(rw.on_line(obstacle_iv[obstacles]).any())
    widths = gap_iv[gaps, 1] - gap_iv[gaps, 0]
    through = (gap_iv[gaps, 0] <= 0) & (gap_iv[gaps, 1] >= 0)
    best = {
        "gap": float(learned.gap_scores[gaps].max()) if len(gaps) else NO_SCORE,
        "object": float(learned.object_scores[obstacles].max()) if len(obstacles) else NO_SCORE,
    }
    away = {
        "gap": np.abs(gap_iv[gaps].mean(axis=1)),
        "object": np.abs(obstacle_iv[obstacles].mean(axis=1)),
    }
    line = rw.line_choice(model, row)
    reach = max(float(np.hypot(*(model.target_c[:2] - model.start))), 1e-9)
    context = [
        float(blocked),
        0.0 if blocked or not through.any() else float(widths[through].max()),
        float(widths.max()) if len(gaps) else 0.0,
        len(gaps),
        len(obstacles),
        row == 0,
        row == model.rows - 1,
        float(model.depths()[row]) / reach,
    ]
    out = np.zeros((len(elements), len(ELEMENT_FEATURES)))
    for i, e in enumerate(elements):
        is_object = e.kind == "object"
        iv = (obstacle_iv if is_object else gap_iv)[e.index]
        of_kind = obstacles if is_object else gaps
        score = float((learned.object_scores if is_object else learned.gap_scores)[e.index])
        mine = away[e.kind][np.flatnonzero(of_kind == e.index)[0]]
        out[i] = [
            is_object,
            score,
            int((learned.object_labels if is_object else learned.gap_labels)[e.index]),
            best["gap"],
            best["object"],
            score - best[e.kind],
            rw.detour(iv[None], np.array([int(is_object)]))[0],
            iv[1] - iv[0],
            iv.mean(),
            int((away[e.kind] < mine - 1e-12).sum()),
            learned.object_features[e.index, 5] if is_object else 0.0,
            *(learned.object_features if is_object else learned.gap_features)[e.index, :5],
            learned.object_features[e.index, 6] if is_object else 0.0,
            line == (e.kind, e.index),
            *context,
        ]
    return out


def row_features(model: rw.RowModel, learned, rows) -> list[np.ndarray]:
    """Per row (len(rows[r]), len(FEATURES)): what the selector knows of each Element."""
    return [element_features(model, learned, r, elements) for r, elements in enumerate(rows)]


def choose(
    features: list[np.ndarray], selector: Selector, paths: list[tuple[int, ...]] | None = None
) -> tuple[int, ...]:
    """The selector's choice: per row the element it rates highest (the first on ties), or,
    among `paths` (an index into each row), the one whose rows it rates highest on average.
    Additive over rows, as s_HLP is a mean over rows: no path needs enumerating."""
    scores = [np.round(selector.score(f), 12) if len(f) else np.zeros(0) for f in features]
    if paths is None:
        return tuple(int(np.argmax(s)) for s in scores)
    totals = [sum(scores[r][i] for r, i in enumerate(p)) for p in paths]
    return paths[int(np.argmax(totals))]
