"""The row model the planner sees: a scene as rows of gaps and obstacles between the start
and the target, with each decision learner's features.

Two scene models share it, so that one planner and one selection serve every mode:

- `TwoRows`: the lab's layout (docs/algorithm.md §4), two rows at fixed depths across the
  table, the paper's features with the mode's quirks (`core.taskspace`);
- `AnyLayout`: the generalised model, rows found from the objects along the start-target
  line, features in the reach frame (`core.layout`).

Both give, per row, where the start-target line crosses it and every element's interval
along the row relative to that crossing (m): what the straight-line rule and the learned
selection's features are measured from.

Planar (x, y) = Unity (x, z), metres.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Protocol

import numpy as np

from pipeline.core import layout as lay
from pipeline.core import taskspace as ts
from pipeline.core.modes import Quirks

HAND_HALF = ts.HAND_WIDTH / 2


class RowModel(Protocol):
    """What the planner and the selection ask of a scene."""

    rows: int
    names: tuple[str, ...]
    start: np.ndarray
    target_c: np.ndarray
    target_bl: np.ndarray
    obstacles_c: np.ndarray
    obstacles_bl: np.ndarray
    gaps_c: np.ndarray
    gap_row: np.ndarray
    obstacle_row: np.ndarray  # -1: in no row

    def gap_features(self) -> np.ndarray: ...
    def object_features(self) -> np.ndarray: ...
    def path_features(self, first, second) -> np.ndarray: ...
    def direction_free(self, index: int) -> np.ndarray: ...
    def path_occluders(self) -> np.ndarray: ...
    def gap_intervals(self) -> np.ndarray: ...
    def obstacle_intervals(self) -> np.ndarray: ...
    def depths(self) -> np.ndarray: ...


def _split(elements) -> tuple[np.ndarray, np.ndarray]:
    """(C rectangles (n, 4), obstacle index or -1 (n,)) of a list of planner Elements."""
    rects = np.array([e.rect_c for e in elements], float).reshape(-1, 4)
    obstacle = np.array([e.index if e.kind == "object" else -1 for e in elements], int)
    return rects, obstacle


@dataclasses.dataclass(frozen=True)
class TwoRows:
    """The lab's two rows (`taskspace.Scene`) with the mode's quirks."""

    scene: ts.Scene
    quirks: Quirks
    rows: int = 2

    def __getattr__(self, name):  # names, start, target_c, obstacles_c, ... of the scene
        return getattr(self.scene, name)

    @functools.cached_property
    def gaps_c(self) -> np.ndarray:
        return ts.gaps_c(self.scene)

    def gap_features(self) -> np.ndarray:
        return ts.gap_features(self.scene)

    def object_features(self) -> np.ndarray:
        return ts.object_features(self.scene)

    def path_features(self, first, second) -> np.ndarray:
        q = self.quirks
        (r1, o1), (r2, o2) = _split(first), _split(second)
        return ts.path_features(
            self.scene,
            r1,
            r2,
            o1 >= 0,
            o2 >= 0,
            ts.TABLE_WIDTH if q.consistent_test_features else ts.DIAG_T,
            walls_as_bl=q.walls_as_bl,
            perpendicular=q.perpendicular_band,
            exact_removal=q.exact_rect_removal,
        )

    def direction_free(self, index: int) -> np.ndarray:
        if index not in self._free:
            test_time = not self.quirks.consistent_test_features
            self._free[index] = ts.direction_free(self.scene, index, test_time=test_time)
        return self._free[index]

    @functools.cached_property
    def _free(self) -> dict:  # obstacle -> its free fractions, as the planner asks
        return {}

    def path_occluders(self) -> np.ndarray:
        return ts.path_occluders(self.scene, self.quirks.walls_as_bl)

    @functools.cached_property
    def _crossings(self) -> np.ndarray:
        """(2,) x where the start-target line crosses each row's depth [m]."""
        s, t = self.scene.start, self.scene.target_c[:2]
        dy = t[1] - s[1]
        slope = (t[0] - s[0]) / dy if abs(dy) > 1e-9 else 0.0
        return s[0] + (self.scene.row_y - s[1]) * slope

    @functools.cached_property
    def _gap_intervals(self) -> np.ndarray:
        bl = self.scene.gaps_bl
        x = self._crossings[self.scene.gap_row]
        return np.column_stack([bl[:, 0] - x, bl[:, 0] + bl[:, 2] - x])

    @functools.cached_property
    def _obstacle_intervals(self) -> np.ndarray:
        c = self.scene.obstacles_c
        x = self._crossings[self.scene.obstacle_row]
        return np.column_stack([c[:, 0] - c[:, 2] / 2 - x, c[:, 0] + c[:, 2] / 2 - x])

    def gap_intervals(self) -> np.ndarray:
        return self._gap_intervals

    def obstacle_intervals(self) -> np.ndarray:
        return self._obstacle_intervals

    def depths(self) -> np.ndarray:
        """(rows,) each row's distance from the start along the start-target line [m]."""
        s, t = self.scene.start, self.scene.target_c[:2]
        v = (t - s) / max(float(np.hypot(*(t - s))), 1e-9)
        return (np.column_stack([self._crossings, self.scene.row_y]) - s) @ v


@dataclasses.dataclass(frozen=True)
class AnyLayout:
    """Any layout (`layout.Layout`): rows found along the start-target line."""

    scene: lay.Layout

    def __getattr__(self, name):
        return getattr(self.scene, name)

    @property
    def rows(self) -> int:
        return self.scene.rows

    @property
    def obstacle_row(self) -> np.ndarray:
        return self.scene.row_of

    def gap_features(self) -> np.ndarray:
        return lay.gap_features(self.scene)

    def object_features(self) -> np.ndarray:
        return lay.object_features(self.scene)

    def path_features(self, first, second) -> np.ndarray:
        (r1, o1), (r2, o2) = _split(first), _split(second)
        return lay.path_features(self.scene, r1, r2, o1, o2)

    def direction_free(self, index: int) -> np.ndarray:
        return self._free[index]

    @functools.cached_property
    def _free(self) -> np.ndarray:
        n = len(self.scene.obstacles_c)
        return lay.direction_free(self.scene) if n else np.zeros((0, 8))

    def path_occluders(self) -> np.ndarray:
        return lay.path_occluders(self.scene)

    def gap_intervals(self) -> np.ndarray:
        return self.scene.gap_u

    def obstacle_intervals(self) -> np.ndarray:
        return self._obstacle_u

    @functools.cached_property
    def _obstacle_u(self) -> np.ndarray:
        return self.scene.obstacle_u()

    def depths(self) -> np.ndarray:
        return self.scene.row_v


def row_model(scene, quirks: Quirks) -> RowModel:
    """The row model of a two-row `taskspace.Scene` or a `layout.Layout`."""
    if isinstance(scene, lay.Layout):
        return AnyLayout(scene)
    if isinstance(scene, ts.Scene):
        return TwoRows(scene, quirks)
    if isinstance(scene, (TwoRows, AnyLayout)):
        return scene
    raise TypeError(f"not a scene: {type(scene).__name__}")


def row_elements(model: RowModel, row: int) -> tuple[np.ndarray, np.ndarray]:
    """(gap indices, obstacle indices) of a row."""
    return np.flatnonzero(model.gap_row == row), np.flatnonzero(model.obstacle_row == row)


def on_line(intervals: np.ndarray) -> np.ndarray:
    """(n,) bool: the hand-wide band along the start-target line meets each interval."""
    return (intervals[:, 0] <= HAND_HALF) & (intervals[:, 1] >= -HAND_HALF)


def line_choice(model: RowModel, row: int) -> tuple[str, int]:
    """The straight-line rule for a row: the obstacle the start-target line runs into (the
    nearest to the line if several), else the gap it passes through (the nearest gap if it
    passes through none): ('object' | 'gap', index)."""
    gaps, obstacles = row_elements(model, row)
    if len(obstacles):
        iv = model.obstacle_intervals()[obstacles]
        hit = on_line(iv)
        if hit.any():
            away = np.abs(iv.mean(axis=1))
            return "object", int(obstacles[np.flatnonzero(hit)[np.argmin(away[hit])]])
    if len(gaps):
        iv = model.gap_intervals()[gaps]
        inside = (iv[:, 0] <= 0) & (iv[:, 1] >= 0)
        away = np.where(inside, 0.0, np.minimum(np.abs(iv[:, 0]), np.abs(iv[:, 1])))
        return "gap", int(gaps[int(np.argmin(away))])
    iv = model.obstacle_intervals()[obstacles]
    return "object", int(obstacles[int(np.argmin(np.abs(iv.mean(axis=1))))])


def line_plan(model: RowModel) -> list[tuple[str, int]]:
    """The straight-line rule's choice in every row."""
    return [line_choice(model, r) for r in range(model.rows)]


def detour(intervals: np.ndarray, kind: np.ndarray) -> np.ndarray:
    """(n,) how far [m] the hand leaves the start-target line to use each element: for a
    gap, from the line to the nearest place the whole hand fits in it (its centre if it is
    narrower than the hand); for an obstacle, from the line to its nearest edge (0 when the
    line runs into it)."""
    lo, hi = intervals[:, 0], intervals[:, 1]
    gap_lo, gap_hi = lo + HAND_HALF, hi - HAND_HALF
    narrow = gap_lo > gap_hi
    mid = (lo + hi) / 2
    gap_lo, gap_hi = np.where(narrow, mid, gap_lo), np.where(narrow, mid, gap_hi)
    to_gap = np.maximum(0.0, np.maximum(gap_lo, -gap_hi))
    to_obstacle = np.maximum(0.0, np.maximum(lo - HAND_HALF, -hi - HAND_HALF))
    return np.where(kind == 1, to_obstacle, to_gap)


def rect_of(model: RowModel, kind: str, index: int) -> np.ndarray:
    return model.obstacles_c[index] if kind == "object" else model.gaps_c[index]
