"""The generalised task-space model (core.layout) and the planner over its N rows on
hand-built scenes with known answers, and their invariances."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.core import arm
from pipeline.core import layout as lay
from pipeline.core import rows as rw
from pipeline.core.modes import quirks
from pipeline.core.planner import plan

GENERAL = quirks("general")
BIG_TABLE = np.array([0.0, 0.0, 20.0, 20.0])  # no table edge near the scene


def _scene(obstacles, target=(0.0, 0.175), start=(0.0, -0.25), table_c=lay.ts.TABLE_C):
    names = [f"o{k}" for k in range(len(obstacles))]
    return lay.layout(obstacles, names, target, start, table_c)


# ---- rows and gaps ---------------------------------------------------------------------------


def test_the_lab_layout_gives_its_two_rows_and_eight_gaps():
    scene = _scene(
        [
            [-0.2, -0.105, 0.05, 0.05],
            [0.0, -0.105, 0.10, 0.05],
            [0.2, -0.105, 0.15, 0.05],
            [-0.2, 0.055, 0.15, 0.05],
            [0.05, 0.055, 0.05, 0.05],
            [0.25, 0.055, 0.10, 0.05],
        ]
    )
    assert scene.rows == 2
    assert scene.row_of.tolist() == [0, 0, 0, 1, 1, 1]
    assert np.allclose(scene.row_v, [0.145, 0.305])  # depths from the start (z = -0.25)
    assert len(scene.gaps_c) == 8 and scene.gap_row.tolist() == [0] * 4 + [1] * 4
    # per row the gaps and obstacles tile the table edge to edge (0.74 m)
    for r in (0, 1):
        gaps, obstacles = scene.row_elements(r)
        width = scene.gaps_c[gaps, 2].sum() + scene.obstacles_c[obstacles, 2].sum()
        assert width == pytest.approx(0.74)
    assert scene.gap_u[0].tolist() == pytest.approx([-0.37, -0.225])


def test_obstacles_overlapping_across_the_reach_open_a_new_row():
    # two obstacles at almost the same depth whose x-extents overlap: not one row
    scene = _scene([[0.0, -0.10, 0.10, 0.05], [0.04, -0.08, 0.10, 0.05], [0.2, 0.05, 0.1, 0.05]])
    assert scene.rows == 3
    assert scene.row_of.tolist() == [0, 1, 2]
    u = scene.obstacle_u()
    for r in range(scene.rows):  # no two obstacles of a row overlap across the reach
        members = np.flatnonzero(scene.row_of == r)
        spans = sorted(u[members].tolist())
        assert all(a[1] <= b[0] for a, b in itertools.pairwise(spans))


def test_obstacles_behind_the_start_or_past_the_target_are_in_no_row():
    scene = _scene([[0.1, -0.30, 0.05, 0.04], [0.0, 0.0, 0.1, 0.05], [-0.1, 0.24, 0.05, 0.02]])
    assert scene.row_of.tolist() == [-1, 0, -1]
    assert scene.rows == 1


def test_no_obstacles_no_rows():
    scene = _scene(np.zeros((0, 4)))
    assert scene.rows == 0 and len(scene.gaps_c) == 0


@pytest.mark.parametrize("n_rows", [1, 3, 6])
def test_any_number_of_rows(n_rows):
    depths = np.linspace(-0.15, 0.12, n_rows)
    obstacles = [[0.1 * (-1) ** k, z, 0.08, 0.03] for k, z in enumerate(depths)]
    scene = _scene(obstacles)
    assert scene.rows == n_rows
    assert np.all(np.diff(scene.row_v) > 0)  # rows ordered from the start


# ---- the reach frame: shifted or turned scenes look the same to the learners -----------------


def _turned(obstacles, target, start, quarter_turns: int, shift):
    """The scene and its table turned by quarter_turns * 90 degrees about the start, then
    shifted: (obstacles, target, start, table)."""
    c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][quarter_turns % 4]
    rot = np.array([[c, -s], [s, c]])
    start = np.asarray(start, float)

    def move(p):
        return rot @ (np.asarray(p, float) - start) + start + shift

    out = []
    for x, y, w, d in [*obstacles, BIG_TABLE]:
        cx, cy = move([x, y])
        out.append([cx, cy, d, w] if quarter_turns % 2 else [cx, cy, w, d])
    return out[:-1], move(target), move(start), np.array(out[-1])


SCATTERED = [
    [-0.15, -0.12, 0.06, 0.05],
    [0.05, -0.10, 0.12, 0.05],
    [0.02, -0.01, 0.05, 0.10],
    [0.18, 0.04, 0.08, 0.04],
    [-0.08, 0.08, 0.10, 0.05],
]


@settings(max_examples=40, deadline=None)
@given(
    quarter_turns=st.integers(0, 3),
    dx=st.floats(-2.0, 2.0),
    dy=st.floats(-2.0, 2.0),
)
def test_rows_gaps_and_task_features_are_invariant_to_shift_and_turn(quarter_turns, dx, dy):
    target, start = (0.03, 0.17), (-0.02, -0.25)
    base = _scene(SCATTERED, target, start, BIG_TABLE)
    obstacles, t2, s2, table = _turned(SCATTERED, target, start, quarter_turns, np.array([dx, dy]))
    moved = _scene(obstacles, t2, s2, table)
    assert moved.row_of.tolist() == base.row_of.tolist()
    assert np.allclose(moved.row_v, base.row_v)
    assert np.allclose(moved.gap_u, base.gap_u, atol=1e-9)
    assert np.allclose(lay.gap_features(moved), lay.gap_features(base), atol=1e-9)
    # the object features but the free space around it (measured in the body frame)
    keep = [0, 1, 2, 3, 4, 6]
    assert np.allclose(
        lay.object_features(moved)[:, keep], lay.object_features(base)[:, keep], atol=1e-9
    )
    line = [rw.line_choice(rw.AnyLayout(s), r) for s in (moved, base) for r in range(s.rows)]
    assert line[: base.rows] == line[base.rows :]


# ---- the straight-line rule --------------------------------------------------------------------


def test_line_rule_moves_what_the_line_runs_into_and_passes_through_gaps_elsewhere():
    scene = _scene([[0.0, -0.105, 0.10, 0.05], [0.2, 0.055, 0.10, 0.05]])
    model = rw.AnyLayout(scene)
    assert rw.line_choice(model, 0) == ("object", 0)
    kind, gap = rw.line_choice(model, 1)
    assert kind == "gap" and scene.gap_u[gap, 0] <= 0 <= scene.gap_u[gap, 1]


# ---- the planner over N rows --------------------------------------------------------------------


class RuleModels:
    """Stand-ins: the widest gaps, no obstacle accepted, the shortest clear path."""

    def __init__(self, far=False):
        self._far = far

    def gaps(self, f):
        return (f[:, 2] > 0.15).astype(int), f[:, 2]

    def objects(self, f):
        return np.zeros(len(f), int), -f[:, 0]

    def paths(self, f):
        score = -f[:, 0] - 10 * f[:, 2]
        return (score >= score.max() - 1e-9).astype(int), score

    def direction(self, free, hand_dir, target_dir):
        return "FL" if hand_dir in ("FL", "LL", "BL") else "FR"

    def arm(self, config, dist, direction):
        return np.asarray(config) + np.array([0.01, -0.01])

    def far(self, name, scores):
        return np.full(len(scores), self._far)


def _plan(scene, models):
    lengths, config, joints = arm.typical_start_state(scene.start)
    return plan(scene, models, lengths, config, joints, GENERAL)


@pytest.mark.parametrize("n_rows", [1, 2, 4, 6])
def test_plan_has_one_element_per_found_row_and_ends_at_the_target(n_rows):
    depths = np.linspace(-0.15, 0.12, n_rows)
    scene = _scene([[0.12 * (-1) ** k, z, 0.08, 0.03] for k, z in enumerate(depths)])
    result = _plan(scene, RuleModels())
    assert len(result.elements) == len(result.decisions) == n_rows
    for r, e in enumerate(result.elements):
        gaps, obstacles = scene.row_elements(r)
        assert e.index in (gaps if e.kind == "gap" else obstacles)
    assert result.steps[-1].action == "target"
    assert result.ood_rows == ()
    assert result.elements in result.candidates


def test_plan_of_a_scene_without_rows_goes_straight_to_the_target():
    scene = _scene([[0.3, 0.2, 0.05, 0.05]])  # past the target
    result = _plan(scene, RuleModels())
    assert result.decisions == () and [s.action for s in result.steps] == ["target"]


def test_far_from_data_rows_are_flagged_and_planned_by_the_line_rule():
    scene = _scene([[0.0, -0.105, 0.10, 0.05], [0.2, 0.055, 0.10, 0.05], [-0.1, 0.1, 0.05, 0.03]])
    result = _plan(scene, RuleModels(far=True))
    assert result.ood_rows == tuple(range(scene.rows))
    expected = rw.line_plan(rw.AnyLayout(scene))
    assert [(e.kind, e.index) for e in result.elements] == expected
    assert set(result.moved) == {i for k, i in expected if k == "object"}
