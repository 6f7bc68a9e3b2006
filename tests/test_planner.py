"""The planner (§8) on hand-built scenes, with small rule-based models standing in for the
learners, and the similarity metric's values."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.core import metric
from pipeline.core import taskspace as ts
from pipeline.core.modes import quirks
from pipeline.core.planner import new_location
from tests.helpers import RuleModels
from tests.helpers import plan_two_rows as _plan

CORRECTED = quirks("corrected")
MIRROR = {
    "FL": "FR",
    "FR": "FL",
    "LL": "RR",
    "RR": "LL",
    "BL": "BR",
    "BR": "BL",
    "FF": "FF",
    "BB": "BB",
}


def _scene(xs1, xs2, widths=(0.05, 0.10, 0.15), mirror=False, row_y=None):
    sign = -1.0 if mirror else 1.0
    obstacles = [[sign * x, -0.105, w, 0.05] for x, w in zip(xs1, widths, strict=True)]
    obstacles += [[sign * x, 0.055, w, 0.05] for x, w in zip(xs2, widths, strict=True)]
    names = [f"o{k}" for k in range(len(obstacles))]
    return ts.planning_scene(obstacles, names, (0.0, 0.175), (0.0, -0.25), row_y=row_y)


def test_plan_has_one_element_per_row_and_ends_at_the_target():
    scene = _scene([-0.25, -0.05, 0.3], [-0.2, 0.02, 0.25])
    p = _plan(scene)
    expected = []
    for kind in p.decisions:
        expected += ["gap"] if kind == "gap" else ["object", "new_location"]
    assert [s.action for s in p.steps] == [*expected, "target"]
    np.testing.assert_allclose(p.steps[-1].end_c[:2], (0.0, 0.175))
    for row, e in enumerate(p.elements):  # each chosen element belongs to its row
        rows = scene.gap_row if e.kind == "gap" else scene.obstacle_row
        assert rows[e.index] == row
    for s in p.steps:  # FK is anchored at the hand: the estimated hand ends each segment
        np.testing.assert_allclose(s.joints["hand"], s.end_c[:2])
    # Steps chain: each starts where the previous ended.
    for a, b in zip(p.steps, p.steps[1:], strict=False):
        np.testing.assert_allclose(a.end_c, b.start_c)


def test_mirrored_scene_gives_mirrored_plan():
    xs1, xs2 = [-0.28, -0.02, 0.2], [-0.15, 0.1, 0.28]
    p = _plan(_scene(xs1, xs2))
    m = _plan(_scene(xs1, xs2, mirror=True))
    assert p.decisions == m.decisions
    assert len(p.steps) == len(m.steps)
    for a, b in zip(p.steps, m.steps, strict=True):
        np.testing.assert_allclose(a.end_c[:2] * [-1, 1], b.end_c[:2], atol=1e-12)
        assert MIRROR.get(a.direction, a.direction) == b.direction


def test_an_empty_row_is_gone_through():
    obstacles = [[-0.2, -0.105, 0.1, 0.05], [0.1, -0.105, 0.15, 0.05]]
    scene = ts.planning_scene(
        obstacles, ["a", "b"], (0.0, 0.175), (0.0, -0.25), row_y=(-0.105, 0.055)
    )
    p = _plan(scene)
    assert p.decisions[1] == "gap"
    assert p.elements[1].index == len(scene.gaps_bl) - 1  # the one edge-to-edge gap
    assert scene.gaps_bl[-1, 2] == pytest.approx(0.74)


class MoveFirstRow(RuleModels):
    """Accepts every object of row 1 (the first three) and every path."""

    def objects(self, f):
        labels = np.zeros(len(f), int)
        labels[:3] = 1
        return labels, np.where(labels == 1, 1.0, -1.0)

    def paths(self, f):
        return np.ones(len(f), int), np.zeros(len(f))


def test_object_rows_insert_the_expected_new_location():
    scene = _scene([-0.25, -0.05, 0.3], [-0.2, 0.02, 0.25])
    p = _plan(scene, MoveFirstRow())
    assert p.candidate_paths > 1  # several accepted pairs: chosen by arm collision
    assert p.collision == min(p.path_collisions)
    # Every gap closed (a hand wider than any gap): both rows must move an obstacle.
    p = _plan(scene, MoveFirstRow(), min_gap_width=1.0)
    assert p.decisions == ("object", "object")
    actions = [s.action for s in p.steps]
    assert actions == ["object", "new_location", "object", "new_location", "target"]
    for k, (obj, new) in enumerate(((p.steps[0], p.steps[1]), (p.steps[2], p.steps[3]))):
        expected = new_location(scene.obstacles_bl[p.elements[k].index], obj.moved_to)
        np.testing.assert_allclose(new.end_c, expected)


def test_gaps_narrower_than_the_hand_are_never_chosen():
    scene = _scene([-0.25, -0.05, 0.3], [-0.2, 0.02, 0.25])
    widths = scene.gaps_bl[:, 2]
    limit = float(np.median(widths))
    for models in (RuleModels(), MoveFirstRow()):
        p = _plan(scene, models, min_gap_width=limit)
        for e in p.elements:
            if e.kind == "gap":
                assert widths[e.index] >= limit


def test_new_location_of_each_block():
    bl = np.array([0.0, 0.0, 0.1, 0.05])
    centre = bl[:2] + bl[2:] / 2
    shift = {b: new_location(bl, b)[:2] - centre for b in MIRROR}
    np.testing.assert_allclose(shift["FR"], (1.25 * 0.1, 1.25 * 0.05))
    np.testing.assert_allclose(shift["FF"], (-0.2 * 0.1, 1.25 * 0.05))
    np.testing.assert_allclose(shift["LL"], (-1.25 * 0.1, 0.2 * 0.05))
    np.testing.assert_allclose(new_location(bl, "BB")[2:], (0.1, 0.075))  # the block's size


def test_metric_values():
    human = metric.Human(
        ("gap", "object"), (3, 4), np.array([0, 0, 0, 1, 0, 0, 0, 0]), np.array([0, 0, 0, 0, 1, 0])
    )
    assert metric.score_elements(human, ("gap", "object"), (3, 4)).s_hlp == 1.0
    assert metric.score_elements(human, ("gap", "object"), (2, 4)).s_hlp == 0.75
    assert metric.score_elements(human, ("object", "object"), (0, 4)).s_hlp == 0.5
    assert metric.score_elements(human, ("object", "gap"), (0, 6)).s_hlp == 0.0
    rows_g, rows_o = np.repeat([0, 1], 4), np.repeat([0, 1], 3)
    ref = metric.score_reference(
        human, ("gap", "gap"), np.array([0, 0, 0, 1, 0, 0, 0, 0]), np.zeros(6), rows_g, rows_o
    )
    # Row 2 planned as a gap: E_2 compares the raw gap outputs of row 2 (all 0) with the
    # ground truth (zeroed in the object row): equal, although D_2 = 0 (Q32).
    assert ref.d == (1, 0) and ref.e == (1, 1) and ref.s_hlp == 0.5
    values = {
        metric.Score((d1, d2), (e1, e2)).s_hlp
        for d1 in (0, 1)
        for d2 in (0, 1)
        for e1 in (0, 1)
        for e2 in (0, 1)
    }
    assert values <= {0, 0.25, 0.5, 0.75, 1.0}
