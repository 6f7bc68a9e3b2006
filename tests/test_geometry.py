"""Geometry primitives (docs/algorithm.md §3): hand-computed cases and the §11.5 lso vectors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipeline.core import exact, planner
from pipeline.core import geometry as g


def test_interval_overlap_semantics():
    assert g.ovl(0, 2, 1, 3) == 1  # s1 <= s2 <= e1
    assert g.ovl(1, 3, 0, 2) == 1  # s2 <= s1 <= e2
    assert g.ovl(0, 1, 1, 2) == 0  # touching
    assert g.ovl(0, 1, 2, 3) == 0  # disjoint
    assert g.ovl(0.5, 0.5, 0, 1) == 0  # degenerate first interval
    assert g.ovl(0, 4, 1, 2) == 1  # containment


def test_area_and_blocks_of_t025_long():
    long_bl = g.c_to_bl([-0.0775, -0.105, 0.15, 0.05])
    blocks = g.direction_blocks(long_bl)
    expected = {  # §11.1
        "FF": [-0.1525, -0.08, 0.15, 0.075], "BB": [-0.1525, -0.205, 0.15, 0.075],
        "LL": [-0.3775, -0.13, 0.225, 0.05], "RR": [-0.0025, -0.13, 0.225, 0.05],
        "FR": [-0.0025, -0.08, 0.225, 0.075], "FL": [-0.3775, -0.08, 0.225, 0.075],
        "BR": [-0.0025, -0.205, 0.225, 0.075], "BL": [-0.3775, -0.205, 0.225, 0.075],
    }  # fmt: skip
    for name, block in zip(g.BLOCKS, blocks, strict=True):
        np.testing.assert_allclose(block, expected[name], atol=1e-12)
    assert g.area(long_bl, long_bl) == pytest.approx(0.15 * 0.05)
    assert g.area(blocks[0], long_bl) == 0  # blocks only touch the object


def test_dir8_labels_and_zero():
    assert g.dir8((0, 0), (0, 1)) == "FF"
    assert g.dir8((0, 0), (1, 1)) == "FR"
    assert g.dir8((0, 0), (-1, -1)) == "BL"
    assert g.dir8((0, 0), (-1, 0)) == "LL"
    assert g.dir8((1, 1), (1, 1)) is None


def test_angle_range():
    assert g.ang([1, 0], [0, 1]) == pytest.approx(np.pi / 2)
    assert g.ang([1, 0], [-1, 0]) == pytest.approx(np.pi)


def test_matlab_colon_is_symmetric_and_exact_at_the_ends():
    v = g.matlab_colon(0.0, 0.1, 1.0)
    assert len(v) == 11 and v[0] == 0.0 and v[-1] == 1.0 and v[5] == 0.5
    np.testing.assert_allclose(v, np.linspace(0, 1, 11), atol=1e-15)
    w = g.matlab_colon(1.0, -0.25, 0.0)
    np.testing.assert_array_equal(w, [1.0, 0.75, 0.5, 0.25, 0.0])
    assert len(g.matlab_colon(0.0, 0.3, 1.0)) == 4  # 0, .3, .6, .9


@pytest.mark.parametrize(
    "p_f, r_end, rects, theta, flip, expected",
    [
        ((0, 0.1), 0.025, [[0, 0.05, 0.023, 0.021]], np.pi / 2, False, 0.76055),
        (
            (0, 0.1),
            0.025,
            [[0, 0.05, 0.023, 0.021], [0.3, 0.3, 0.1, 0.1]],
            np.pi / 2,
            False,
            0.38028,
        ),
        ((0.1, 0.05), 0.025, [[0.05, 0.03, 0.033, 0.027]], np.arctan2(0.05, 0.1), False, 0.97160),
        ((0.1, 0.05), 0.065, [[0.05, 0.03, 0.033, 0.027]], np.arctan2(0.05, 0.1), True, 0.59004),
    ],
)
def test_lso_synthetic_vectors(p_f, r_end, rects, theta, flip, expected):
    """docs/algorithm.md §11.5."""
    assert g.lso((0, 0), p_f, 0.025, r_end, np.array(rects), theta, flip) == pytest.approx(
        expected, abs=1e-4
    )


def test_lso_is_zero_far_away_and_one_for_a_covered_rect():
    assert (
        g.lso((0, 0), (0, 0.1), 0.025, 0.025, np.array([[1, 1, 0.1, 0.1]]), np.pi / 2, False) == 0
    )
    # A rectangle inside the swept band: lines every 1 cm, points every 4.1 mm, so the
    # bounding box of the marked points covers most of it: 0.04 x 0.0449 of 0.05 x 0.05.
    value = g.lso(
        (0, -0.1),
        (0, 0.1),
        0.05,
        0.05,
        np.array([[0, 0, 0.05, 0.05]]),
        np.pi / 2,
        False,
        perpendicular=True,
    )
    assert value == pytest.approx(0.04 * (11 * 0.2 / 49) / 0.05**2)


def test_free_fractions_sum_occluder_overlaps():
    rect = np.array([0.0, 0.0, 0.1, 0.05])
    assert np.all(g.free_fractions(rect, rect[None, :]) == 1)  # itself: harmless
    # An occluder covering the whole RR block.
    rr_block = g.direction_blocks(rect)[3]
    free = g.free_fractions(rect, np.vstack([rr_block, rr_block]))
    assert free[3] == pytest.approx(-1.0)  # summed, not unioned, as the reference does


def test_same_rect_modes():
    rects = np.array([[0.1, 0.2, 0.3, 0.4], [0.2, 0.1, 0.3, 0.4], [1, 1, 1, 1]])
    # A zero sum of differences also matches the second row (Q47); exact equality does not.
    assert g.same_rect(rects, rects[0], exact=False).tolist() == [True, True, False]
    assert g.same_rect(rects, rects[0], exact=True).tolist() == [True, False, False]
    both = g.same_rect(rects, rects[[0, 2]], exact=True)  # broadcasting over targets
    assert both.tolist() == [[True, False, False], [False, False, True]]


def test_vectorised_colon_matches_the_scalar_definition():
    rng = np.random.default_rng(1)
    lo = rng.uniform(-0.5, 0.5, 200)
    t = rng.choice([-1.0, 1.0], 200) * rng.uniform(0.0, 1.0, 200)
    width = rng.uniform(0.01, 0.2, 200)
    hi = lo + width * t
    d = width * t / 10
    values, lengths = g._colon_rows(lo, d, hi, 10)
    for k in range(200):
        expected = g.matlab_colon(lo[k], d[k], hi[k])
        assert lengths[k] == len(expected)
        np.testing.assert_array_equal(values[k, : lengths[k]], expected)


def _lso_reference(p_i, p_f, r_start, r_end, rects_c, theta, flip, lines=10):
    """docs/algorithm.md §3.7 written out step by step, one scan line and one point at a
    time: the scalar definition the vectorised lso_batch must equal."""
    tx, ty = (np.cos(theta), np.sin(theta)) if flip else (np.sin(theta), np.cos(theta))
    step = (r_start + r_end) / lines
    spans = []
    for point in (p_i, p_f):
        for c, t in ((point[0], tx), (point[1], ty)):
            lo, hi = c - r_start * t, c + r_end * t
            spans.append([lo] * lines if lo == hi else list(g.matlab_colon(lo, step * t, hi)))
    n_lines = min(len(sp) for sp in spans)
    xi, yi, xf, yf = spans
    total = 0.0
    for x, y, w, h in rects_c:
        x0, x1, y0, y1 = x - w / 2, x + w / 2, y - h / 2, y + h / 2
        box = None
        for k in range(n_lines):
            for j in range(50):
                f = j / 49
                px = xi[k] + f * (xf[k] - xi[k])
                py = yi[k] + f * (yf[k] - yi[k])
                if x0 <= px <= x1 and y0 <= py <= y1:
                    box = (
                        [px, px, py, py]
                        if box is None
                        else [min(box[0], px), max(box[1], px), min(box[2], py), max(box[3], py)]
                    )
        if box is not None:
            total += (box[1] - box[0]) * (box[3] - box[2]) / (w * h)
    return total / len(rects_c)


@pytest.mark.parametrize("flip", [False, True])
def test_batched_lso_equals_the_scalar_definition(flip):
    rng = np.random.default_rng(2 + flip)
    rects = np.column_stack(
        [
            rng.uniform(-0.2, 0.2, 6),
            rng.uniform(-0.1, 0.1, 6),
            rng.uniform(0.03, 0.15, 6),
            np.full(6, 0.05),
        ]
    )
    p_i = rng.uniform(-0.2, 0.2, (20, 2))
    p_f = rng.uniform(-0.2, 0.2, (20, 2))
    theta = rng.uniform(-np.pi, np.pi, 20)
    include = rng.random((20, 6)) > 0.3
    batch = g.lso_batch(p_i, p_f, 0.025, 0.04, rects, theta, flip, include=include)
    assert np.count_nonzero(batch) >= 5  # the cases exercise overlaps, not just zeros
    for k in range(20):
        kept = rects[include[k]]
        expected = (
            _lso_reference(p_i[k], p_f[k], 0.025, 0.04, kept, theta[k], flip) if len(kept) else 0.0
        )
        assert batch[k] == pytest.approx(expected, abs=1e-12), k


def test_lso_batch_equals_the_dense_definition_on_random_bands():
    """The sparse evaluation (only segment-rectangle pairs whose boxes meet) gives exactly
    the dense §3.7 values: per rectangle the inside points' bounding box over its area."""
    rng = np.random.default_rng(3)
    for _ in range(60):
        s, m = int(rng.integers(1, 20)), int(rng.integers(1, 10))
        p_i = rng.uniform(-0.4, 0.4, (s, 2))
        p_f = p_i + rng.normal(0, 0.15, (s, 2))
        rects = np.column_stack([rng.uniform(-0.4, 0.4, (m, 2)), rng.uniform(0.01, 0.2, (m, 2))])
        theta = rng.uniform(-np.pi, np.pi, s)
        include = rng.random((s, m)) < 0.8
        got = g.lso_batch(p_i, p_f, 0.02, 0.05, rects, theta, flip=True, include=include)
        for k in range(s):
            values = []
            for j in range(m):
                if not include[k, j]:
                    continue
                px, py = _band_points(p_i[k], p_f[k], 0.02, 0.05, theta[k])
                x0, y0 = rects[j, 0] - rects[j, 2] / 2, rects[j, 1] - rects[j, 3] / 2
                inside = (px >= x0) & (px <= x0 + rects[j, 2]) & (py >= y0)
                inside &= py <= y0 + rects[j, 3]
                box = (np.ptp(px[inside]) * np.ptp(py[inside])) if inside.any() else 0.0
                values.append(box / (rects[j, 2] * rects[j, 3]))
            assert got[k] == pytest.approx(np.mean(values) if values else 0.0, abs=1e-12)


def _band_points(p_i, p_f, r_start, r_end, theta, lines=10, points=50):
    """The band's sample points, plainly: `lines` + 1 offset copies of the segment along
    (cos, sin) theta from -r_start to +r_end, each sampled at `points` points."""
    t = np.array([np.cos(theta), np.sin(theta)])
    offsets = np.linspace(-r_start, r_end, lines + 1)
    k = np.linspace(0.0, 1.0, points)
    pts = [(p_i + o * t) + k[:, None] * (p_f - p_i) for o in offsets]
    pts = np.vstack(pts)
    return pts[:, 0], pts[:, 1]


def test_lso_batch_prefilter_drops_only_pairs_without_points_inside(monkeypatch):
    """The boxes of the lines' end points pick the pairs examined: the result is the one of
    examining every included pair, bit for bit, on bands of every size (points, segments
    a few ulps long, far from the origin, with a NaN end)."""
    rng = np.random.default_rng(11)
    cases = []
    for scale in (1.0, 1e-9, 1e6):
        s, m = 30, 8
        p_i = rng.uniform(-0.4, 0.4, (s, 2)) * scale
        p_f = p_i + rng.normal(0, 0.15, (s, 2)) * scale
        p_f[:3] = p_i[:3]  # points
        p_f[3:6] = np.nextafter(p_i[3:6], np.inf)  # one ulp long
        rects = np.column_stack(
            [rng.uniform(-0.4, 0.4, (m, 2)) * scale, rng.uniform(0.01, 0.2, (m, 2)) * scale]
        )
        cases.append((p_i, p_f, rects, 0.02 * scale, 0.05 * scale))
    p_i, p_f, rects, r0, r1 = cases[0]
    p_f = p_f.copy()
    p_f[7, 0] = np.nan
    cases.append((p_i, p_f, rects, r0, r1))
    fast = []
    for p_i, p_f, rects, r0, r1 in cases:
        theta = rng.uniform(-np.pi, np.pi, len(p_i))
        for flip in (False, True):
            args = (p_i, p_f, r0, r1, rects, theta, flip)
            fast.append((args, g.lso_batch(*args)))
    monkeypatch.setattr(g, "_touching", lambda x, y, valid, bl, include: np.nonzero(include))
    for args, got in fast:
        with np.errstate(invalid="ignore"):
            dense = g.lso_batch(*args)
        assert got.tobytes() == dense.tobytes()
    assert any(np.count_nonzero(got) > 3 for _, got in fast)


@given(st.floats(-10, 10), st.floats(-10, 10))
def test_heading_is_cos_and_sin_of_arctan2(dx, dy):
    c, s = exact.heading(dx, dy)
    theta = np.arctan2(dy, dx)
    assert c == pytest.approx(np.cos(theta), abs=1e-15)
    assert s == pytest.approx(np.sin(theta), abs=1e-15)


def test_heading_of_a_zero_vector_follows_arctan2():
    assert exact.heading([0.0, -0.0], [0.0, 0.0]).tolist() == [[1.0, 0.0], [-1.0, 0.0]]


@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
def test_the_link_band_turns_to_the_lesser_arctan2(ux, uy, vx, vy):
    u, v = np.array([ux, uy]), np.array([vx, vy])
    a, b = np.arctan2(uy, ux), np.arctan2(vy, vx)
    if abs(a - b) > 1e-9:
        assert planner._angle_less(u, v) == (a < b)
    assert not (planner._angle_less(u, v) and planner._angle_less(v, u))
    assert not planner._angle_less(u, u)
