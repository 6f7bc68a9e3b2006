"""Free corridors over the table: known answers on hand-built layouts."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pipeline.deploy import corridor

TABLE = (0.74, 0.6)


def _row_with_gap(gap: float, centre: float = 0.0, y: float = 0.3) -> np.ndarray:
    """Two boxes filling a row from edge to edge but for one gap of `gap` m at `centre`."""
    left_w = TABLE[0] / 2 + centre - gap / 2
    right_w = TABLE[0] / 2 - centre - gap / 2
    return np.array(
        [
            [-TABLE[0] / 2 + left_w / 2, y, left_w, 0.05],
            [TABLE[0] / 2 - right_w / 2, y, right_w, 0.05],
        ]
    )


def test_empty_table_is_open():
    width = corridor.corridor_width(np.zeros((0, 4)), np.zeros(0, bool), TABLE, (0, 0), (0, 0.5))
    assert width == np.inf


@pytest.mark.parametrize("gap", [0.08, 0.12, 0.2])
def test_width_is_the_gap_of_a_wall(gap):
    rects = _row_with_gap(gap, centre=0.1)
    width = corridor.corridor_width(rects, np.zeros(2, bool), TABLE, (0, 0), (0, 0.5))
    assert width == pytest.approx(gap, abs=2 * corridor.RESOLUTION)


def test_a_closed_wall_has_no_corridor():
    rects = np.array([[0.0, 0.3, TABLE[0], 0.05]])
    assert corridor.corridor_width(rects, np.zeros(1, bool), TABLE, (0, 0), (0, 0.5)) == 0.0
    path = corridor.corridor_path(rects, np.zeros(1, bool), TABLE, (0, 0), (0, 0.5), 0.03)
    assert path is None


def test_path_passes_through_the_gap_and_avoids_the_boxes():
    rects = _row_with_gap(0.2, centre=0.15)
    path = corridor.corridor_path(rects, np.zeros(2, bool), TABLE, (0, 0), (0, 0.5), 0.06)
    assert path is not None
    np.testing.assert_allclose(path[0], (0, 0))
    np.testing.assert_allclose(path[-1], (0, 0.5))
    dense = np.concatenate(
        [a + np.linspace(0, 1, 50)[:, None] * (b - a) for a, b in itertools.pairwise(path)]
    )
    at_row = dense[np.abs(dense[:, 1] - 0.3) < 0.025]
    assert len(at_row) and np.all(np.abs(at_row[:, 0] - 0.15) <= 0.1 - 0.06 + 0.012)
    assert corridor.corridor_path(rects, np.zeros(2, bool), TABLE, (0, 0), (0, 0.5), 0.11) is None


def test_cylinders_are_round():
    # A cylinder of diameter 0.2 at the centre: a box of the same size would block x in
    # [-0.1, 0.1] at y = 0.2 +- 0.1; a disc leaves its corners free.
    rects = np.array([[0.0, 0.3, 0.2, 0.2]])
    box = corridor._grid(rects, np.array([False]), TABLE)[0]
    disc = corridor._grid(rects, np.array([True]), TABLE)[0]
    assert (disc > 0).sum() > (box > 0).sum()
