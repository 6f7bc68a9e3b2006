"""Planar geometry of the task space (hlp-reference.md §3), pure numpy.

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
    s1, e1, s2, e2 = np.broadcast_arrays(
        *(np.asarray(v, dtype=np.float64) for v in (s1, e1, s2, e2))
    )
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
    rows = [
        (x, y + h, w, ah),  # FF
        (x, y - ah, w, ah),  # BB
        (x - aw, y, aw, h),  # LL
        (x + w, y, aw, h),  # RR
        (x + w, y + h, aw, ah),  # FR
        (x - aw, y + h, aw, ah),  # FL
        (x + w, y - ah, aw, ah),  # BR
        (x - aw, y - ah, aw, ah),  # BL
    ]
    return np.stack([np.stack(np.broadcast_arrays(*row), axis=-1) for row in rows], axis=-2)


def free_fractions(rect_bl: np.ndarray, occluders_bl: np.ndarray) -> np.ndarray:
    """Free fraction of each direction block of one object (§3.6), shape (8,).

    free_b = (area(b) - sum_o area(b, o)) / area(b); overlaps are summed, not unioned.
    """
    blocks = direction_blocks(rect_bl)  # (8, 4)
    occ = area(blocks[:, None, :], np.asarray(occluders_bl)[None, :, :]).sum(axis=1)
    full = blocks[:, 2] * blocks[:, 3]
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


def _span(p: float, t: float, r_start: float, r_end: float, step: float, lines: int):
    lo = p - r_start * t
    hi = p + r_end * t
    if lo == hi:
        return np.full(lines, lo)
    return matlab_colon(lo, step * t, hi)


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
    """Line-sampling overlap of a swept segment with rectangles (§3.7).

    Copies of the segment p_i -> p_f, offset along (tx, ty) from -r_start to +r_end in
    `lines` steps, are sampled at 50 points each; for every rectangle the bounding box of the
    points inside it is divided by the rectangle's area; the result is the mean over *all*
    rectangles (hit or not).

    Args:
        p_i, p_f: segment end points (x, y) [m].
        r_start, r_end: band extent behind and ahead of the segment [m].
        rects_c: rectangles in C format, shape (M, 4).
        theta: angle [rad]; flip=True offsets along (cos, sin), flip=False along (sin, cos)
            (the reference's sheared band, Q6), or (-sin, cos) when `perpendicular`.
        lines: R, the number of steps across the band.
    """
    rects_c = np.asarray(rects_c, dtype=np.float64).reshape(-1, 4)
    if len(rects_c) == 0:
        return 0.0
    if flip:
        tx, ty = np.cos(theta), np.sin(theta)
    elif perpendicular:
        tx, ty = -np.sin(theta), np.cos(theta)
    else:
        tx, ty = np.sin(theta), np.cos(theta)
    step = (r_start + r_end) / lines
    spans = [
        _span(p[c], t, r_start, r_end, step, lines)
        for p in (p_i, p_f)
        for c, t in ((0, tx), (1, ty))
    ]
    n = min(len(s) for s in spans)
    xi, yi, xf, yf = (s[:n] for s in spans)
    px = _linspace_rows(xi, xf).reshape(1, -1)
    py = _linspace_rows(yi, yf).reshape(1, -1)
    bl = c_to_bl(rects_c)
    x0, y0 = bl[:, 0:1], bl[:, 1:2]
    x1, y1 = x0 + bl[:, 2:3], y0 + bl[:, 3:4]
    inside = (px >= x0) & (px <= x1) & (py >= y0) & (py <= y1)  # (M, points)
    hit = inside.any(axis=1)
    dx = np.where(inside, px, -np.inf).max(axis=1) - np.where(inside, px, np.inf).min(axis=1)
    dy = np.where(inside, py, -np.inf).max(axis=1) - np.where(inside, py, np.inf).min(axis=1)
    ratio = np.where(hit, dx * dy, 0.0) / (bl[:, 2] * bl[:, 3])
    return float(ratio.sum() / len(rects_c))


def _linspace_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rows of MATLAB linspace(a_k, b_k, 50): a + k (b - a) / 49, end points exact."""
    k = np.arange(POINTS_PER_LINE)
    out = a[:, None] + k[None, :] * ((b - a) / (POINTS_PER_LINE - 1))[:, None]
    out[:, 0] = a
    out[:, -1] = b
    return out


def remove_rect(rects: np.ndarray, target: np.ndarray, exact: bool) -> np.ndarray:
    """Drop rows equal to `target` (§3.8): by a zero sum of differences (reference, Q47)
    or by exact row equality."""
    rects = np.asarray(rects, dtype=np.float64)
    if exact:
        keep = ~np.all(rects == np.asarray(target), axis=1)
    else:
        keep = np.sum(rects - np.asarray(target), axis=1) != 0
    return rects[keep]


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
