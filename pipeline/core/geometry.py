"""Planar geometry of the task space (docs/algorithm.md §3), pure numpy.

The planning plane is Unity's (x, z); here its second coordinate is called y, as in the
reference. Rectangles are float arrays of shape (..., 4) in one of two formats:
    BL = [x_left, y_bottom, width, depth]   (MATLAB's rectangle format)
    C  = [x_centre, y_centre, width, depth]
All lengths in metres, angles in radians.
"""

from __future__ import annotations

import numpy as np

ALPHA = 1.5  # direction-block scale (reference §2 scaling_factor)
# Direction-block order of §3.5 (note: not the order of the dir8 table).
BLOCKS = ("FF", "BB", "LL", "RR", "FR", "FL", "BR", "BL")
_DIR8 = {  # (sign dx, sign dy) -> label, §3.3; (0, 0) has no label
    (0, 1): "FF", (1, 1): "FR", (1, 0): "RR", (1, -1): "BR",
    (0, -1): "BB", (-1, -1): "BL", (-1, 0): "LL", (-1, 1): "FL",
}  # fmt: skip
POINTS_PER_LINE = 50


def c_to_bl(rect_c: np.ndarray) -> np.ndarray:
    """C -> BL: subtract half the width and depth from the centre."""
    r = np.array(rect_c, dtype=np.float64)
    r[..., 0] -= r[..., 2] / 2
    r[..., 1] -= r[..., 3] / 2
    return r


def bl_centre(rect_bl: np.ndarray) -> np.ndarray:
    """Centre (x, y) of BL rectangles, shape (..., 2)."""
    r = np.asarray(rect_bl, dtype=np.float64)
    return np.stack([r[..., 0] + r[..., 2] / 2, r[..., 1] + r[..., 3] / 2], axis=-1)


def ovl(s1, e1, s2, e2):
    """Overlap length of intervals [s1, e1] and [s2, e2] (§3.1), broadcasting.

    If s1 <= s2 <= e1: min(e1, e2) - s2; elif s2 <= s1 <= e2: min(e1, e2) - s1; else 0.
    """
    s1, e1, s2, e2 = (np.asarray(v, dtype=np.float64) for v in (s1, e1, s2, e2))
    first = (s1 <= s2) & (s2 <= e1)
    second = ~first & (s2 <= s1) & (s1 <= e2)
    lo = np.minimum(e1, e2)
    return np.where(first, lo - s2, np.where(second, lo - s1, 0.0))


def area(a_bl: np.ndarray, b_bl: np.ndarray) -> np.ndarray:
    """Intersection area of BL rectangles (§3.2), broadcasting over leading axes."""
    a = np.asarray(a_bl, dtype=np.float64)
    b = np.asarray(b_bl, dtype=np.float64)
    ox = ovl(a[..., 0], a[..., 0] + a[..., 2], b[..., 0], b[..., 0] + b[..., 2])
    oy = ovl(a[..., 1], a[..., 1] + a[..., 3], b[..., 1], b[..., 1] + b[..., 3])
    return np.where(ox != 0, ox * oy, 0.0)


def dir8(p_start, p_end) -> str | None:
    """Discrete direction of the net displacement p_start -> p_end (§3.3); None if zero."""
    d = np.asarray(p_end, dtype=np.float64) - np.asarray(p_start, dtype=np.float64)
    return _DIR8.get((int(np.sign(d[0])), int(np.sign(d[1]))))


def ang(u, v) -> np.ndarray:
    """Unsigned angle between vectors (§3.4), radians in [0, pi], over the last axis."""
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    cos = np.sum(u * v, axis=-1) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1))
    return np.arccos(cos)


def direction_blocks(rect_bl: np.ndarray, alpha: float = ALPHA) -> np.ndarray:
    """The eight blocks around a BL rectangle (§3.5), shape (..., 8, 4), order BLOCKS."""
    r = np.asarray(rect_bl, dtype=np.float64)
    x, y, w, h = (r[..., i] for i in range(4))
    aw, ah = alpha * w, alpha * h
    left, right, front, back = x - aw, x + w, y + h, y - ah
    columns = (  # per field, the blocks in BLOCKS order: FF BB LL RR FR FL BR BL
        (x, x, left, right, right, left, right, left),
        (front, back, y, y, front, front, back, back),
        (w, w, aw, aw, aw, aw, aw, aw),
        (ah, ah, h, h, ah, ah, ah, ah),
    )
    return np.stack([np.stack(c, axis=-1) for c in columns], axis=-1)


def free_fractions(rect_bl: np.ndarray, occluders_bl: np.ndarray) -> np.ndarray:
    """Free fraction of each direction block of an object (§3.6), shape (8,) for one BL
    rectangle (4,), (n, 8) for n of them.

    free_b = (area(b) - sum_o area(b, o)) / area(b); overlaps are summed, not unioned.
    """
    blocks = direction_blocks(rect_bl)  # (..., 8, 4)
    occ = area(blocks[..., :, None, :], np.asarray(occluders_bl)).sum(axis=-1)
    full = blocks[..., 2] * blocks[..., 3]
    return (full - occ) / full


def matlab_colon(a: float, d: float, b: float) -> np.ndarray:
    """MATLAB's a:d:b for d != 0: n from a round-off tolerance, built symmetrically."""
    tol = 2.0 * np.finfo(float).eps * max(abs(a), abs(b))
    sig = np.sign(d)
    if (a < b and d < 0) or (b < a and d > 0):
        return np.zeros(0)
    n = int(np.round((b - a) / d))
    if sig * (a + n * d - b) > tol:
        n -= 1
    c = a + n * d
    if sig * (c - b) > -tol:
        c = b
    v = np.zeros(n + 1)
    k = np.arange(n // 2 + 1)
    v[k] = a + k * d
    v[n - k] = c - k * d
    if n % 2 == 0:
        v[n // 2] = (a + c) / 2
    return v


def _colon_rows(lo: np.ndarray, d: np.ndarray, hi: np.ndarray, lines: int):
    """Vectorised `matlab_colon(lo, d, hi)` per element, plus the reference's special case:
    lo == hi gives `lines` copies of lo. Returns values (S, lines + 2) and lengths (S,)."""
    eps = np.finfo(float).eps
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.round((hi - lo) / d)
    n = np.where(np.isfinite(n), n, 0).astype(np.int64)
    tol = 2.0 * eps * np.maximum(np.abs(lo), np.abs(hi))
    sig = np.sign(d)
    n = np.where(sig * (lo + n * d - hi) > tol, n - 1, n)
    c = lo + n * d
    c = np.where(sig * (c - hi) > -tol, hi, c)
    k = np.arange(lines + 2)[None, :]
    nn = n[:, None]
    v = np.where(k <= nn // 2, lo[:, None] + k * d[:, None], c[:, None] - (nn - k) * d[:, None])
    v = np.where((nn % 2 == 0) & (k == nn // 2), ((lo + c) / 2)[:, None], v)
    same = lo == hi
    v = np.where(same[:, None], lo[:, None], v)
    length = np.where(same, lines, n + 1)
    return v, length


def lso_batch(
    p_i: np.ndarray,
    p_f: np.ndarray,
    r_start,
    r_end,
    rects_c: np.ndarray,
    theta,
    flip: bool,
    include: np.ndarray | None = None,
    lines: int = 10,
    perpendicular: bool = False,
    heading: np.ndarray | None = None,
) -> np.ndarray:
    """Line-sampling overlap (§3.7) of S segments against one rectangle list, shape (S,).

    Copies of each segment p_i -> p_f, offset along (tx, ty) from -r_start to +r_end in
    `lines` steps (MATLAB colon semantics), are sampled at 50 points each (MATLAB
    linspace); for every rectangle the bounding box of the points inside it (inclusive) is
    divided by the rectangle's area; the result is the mean over all included rectangles,
    hit or not.

    Args:
        p_i, p_f: (S, 2) segment end points [m].
        r_start, r_end: band extent behind and ahead [m], scalars or (S,).
        rects_c: (M, 4) rectangles, C format.
        theta: (S,) or scalar angle [rad]. flip=True offsets along (cos, sin); flip=False
            along (sin, cos), the reference's sheared band (Q6), or along (-sin, cos) when
            `perpendicular`.
        include: (S, M) which rectangles count for each segment (default all).
        lines: R, the number of steps across the band.
        heading: (S, 2) or (2,) (cos θ, sin θ) in place of theta (None): the stages pass
            `exact.heading` so that no CPU's cos and sin move a point across an edge.
    """
    p_i = np.atleast_2d(np.asarray(p_i, dtype=np.float64))
    p_f = np.atleast_2d(np.asarray(p_f, dtype=np.float64))
    s = len(p_i)
    rects_c = np.asarray(rects_c, dtype=np.float64).reshape(-1, 4)
    include = np.ones((s, len(rects_c)), bool) if include is None else np.asarray(include)
    r_start = np.broadcast_to(np.asarray(r_start, dtype=np.float64), (s,))
    r_end = np.broadcast_to(np.asarray(r_end, dtype=np.float64), (s,))
    if heading is None:
        theta = np.broadcast_to(np.asarray(theta, dtype=np.float64), (s,))
        cos, sin = np.cos(theta), np.sin(theta)
    else:
        cos, sin = np.broadcast_to(np.asarray(heading, dtype=np.float64), (s, 2)).T
    if flip:
        tx, ty = cos, sin
    elif perpendicular:
        tx, ty = -sin, cos
    else:
        tx, ty = sin, cos
    step = (r_start + r_end) / lines
    # the four spans (x and y of both end points) in one call: (4, S) stacked, elementwise
    p = np.stack([p_i[:, 0], p_i[:, 1], p_f[:, 0], p_f[:, 1]])
    t = np.stack([tx, ty, tx, ty])
    values, lengths = _colon_rows(
        (p - r_start * t).ravel(), (step * t).ravel(), (p + r_end * t).ravel(), lines
    )
    n_lines = lengths.reshape(4, s).min(axis=0)  # (S,)
    xi, yi, xf, yf = values.reshape(4, s, lines + 2)
    k = np.arange(POINTS_PER_LINE)
    # MATLAB linspace(a, b, 50): a + k (b - a) / 49, both end points exact. (S, lines+2, 50)
    px = xi[..., None] + k * ((xf - xi) / (POINTS_PER_LINE - 1))[..., None]
    py = yi[..., None] + k * ((yf - yi) / (POINTS_PER_LINE - 1))[..., None]
    px[..., 0], px[..., -1] = xi, xf
    py[..., 0], py[..., -1] = yi, yf
    valid = (np.arange(px.shape[1])[None, :] < n_lines[:, None])[..., None]  # (S, L, 1)
    px = np.where(valid, px, np.nan).reshape(s, -1)
    py = np.where(valid, py, np.nan).reshape(s, -1)
    bl = c_to_bl(rects_c)
    area_m = bl[:, 2] * bl[:, 3]
    ratio = np.zeros((s, len(bl)))
    # Only (segment, rectangle) pairs whose bounding boxes meet can have a point inside; the
    # others contribute exactly 0, as in the dense computation.
    si, mi = _touching((xi, xf), (yi, yf), valid[..., 0], bl, include)
    x0, y0 = bl[mi, 0:1], bl[mi, 1:2]
    x1, y1 = x0 + bl[mi, 2:3], y0 + bl[mi, 3:4]
    qx, qy = np.take(px, si, axis=0), np.take(py, si, axis=0)
    inside = qx >= x0  # (pairs, points)
    inside &= qx <= x1
    inside &= qy >= y0
    inside &= qy <= y1
    hit = inside.any(axis=1)
    dx = qx.max(axis=1, where=inside, initial=-np.inf) - qx.min(
        axis=1, where=inside, initial=np.inf
    )
    dy = qy.max(axis=1, where=inside, initial=-np.inf) - qy.min(
        axis=1, where=inside, initial=np.inf
    )
    ratio[si, mi] = np.where(hit, dx * dy, 0.0) / area_m[mi]
    if not np.all(area_m > 0):  # a degenerate rectangle: 0 / 0 for every segment, as before
        ratio[:, area_m <= 0] = np.nan
    count = include.sum(axis=1)
    return np.where(count > 0, ratio.sum(axis=1) / np.maximum(count, 1), 0.0)


def _touching(x_ends, y_ends, valid, bl, include) -> tuple[np.ndarray, np.ndarray]:
    """(segment, rectangle) index pairs, included, whose point and rectangle boxes meet.

    A segment's point box is that of its valid lines' end points (`x_ends`, `y_ends`: each
    (start, end), (S, L)): a line's sampled points lie between its two end points (the
    linspace steps fall short of the far end by a 49th of the line), and NaN points are
    left out, as they are from the points themselves."""
    with np.errstate(invalid="ignore"):
        lo_x = np.fmin.reduce(np.fmin(*x_ends), axis=1, where=valid, initial=np.inf)
        hi_x = np.fmax.reduce(np.fmax(*x_ends), axis=1, where=valid, initial=-np.inf)
        lo_y = np.fmin.reduce(np.fmin(*y_ends), axis=1, where=valid, initial=np.inf)
        hi_y = np.fmax.reduce(np.fmax(*y_ends), axis=1, where=valid, initial=-np.inf)
    meet = (
        (lo_x[:, None] <= bl[None, :, 0] + bl[None, :, 2])
        & (hi_x[:, None] >= bl[None, :, 0])
        & (lo_y[:, None] <= bl[None, :, 1] + bl[None, :, 3])
        & (hi_y[:, None] >= bl[None, :, 1])
        & include
    )
    return np.nonzero(meet)


def lso(
    p_i,
    p_f,
    r_start: float,
    r_end: float,
    rects_c: np.ndarray,
    theta: float,
    flip: bool,
    lines: int = 10,
    perpendicular: bool = False,
) -> float:
    """`lso_batch` for one segment."""
    rects_c = np.asarray(rects_c, dtype=np.float64).reshape(-1, 4)
    if len(rects_c) == 0:
        return 0.0
    return float(
        lso_batch(
            [p_i],
            [p_f],
            r_start,
            r_end,
            rects_c,
            theta,
            flip,
            lines=lines,
            perpendicular=perpendicular,
        )[0]
    )


def same_rect(rects: np.ndarray, targets: np.ndarray, exact: bool) -> np.ndarray:
    """Which of `rects` (M, 4) equal each target (..., 4): mask (..., M) (§3.8).

    The reference matches on a zero sum of signed differences (Q47); `exact` compares the
    rows element by element.
    """
    rects = np.asarray(rects, dtype=np.float64)
    targets = np.asarray(targets, dtype=np.float64)[..., None, :]
    if exact:
        return np.all(rects == targets, axis=-1)
    return np.sum(rects - targets, axis=-1) == 0


def rect_distance(a_bl: np.ndarray, b_bl: np.ndarray) -> np.ndarray:
    """Euclidean gap between BL rectangles (0 when they touch or overlap), broadcasting."""
    a = np.asarray(a_bl, dtype=np.float64)
    b = np.asarray(b_bl, dtype=np.float64)
    gx = np.maximum(
        0.0, np.maximum(a[..., 0] - (b[..., 0] + b[..., 2]), b[..., 0] - (a[..., 0] + a[..., 2]))
    )
    gy = np.maximum(
        0.0, np.maximum(a[..., 1] - (b[..., 1] + b[..., 3]), b[..., 1] - (a[..., 1] + a[..., 3]))
    )
    return np.hypot(gx, gy)
