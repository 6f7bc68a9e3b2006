"""Arithmetic whose result is the same on every x86-64 CPU (docs/decisions.md, "The same
bytes on any machine").

BLAS kernels (chosen per CPU by OpenBLAS) and numpy's SIMD paths for transcendental
functions may round differently in the last bit. Three rules keep the segment stage's
outputs byte-identical anyway:
- small products are written as elementwise IEEE operations (`dot2`), never BLAS;
- a direction that feeds a decision (a point in or out of a rectangle) is a unit vector
  from +, *, / and sqrt (`heading`), never cos and sin of an arctan2;
- every float a stage writes is snapped to RESOLUTION (`snap`), far below the trackers'
  0.1 mm, so a last-bit difference is rounded away (unless a value lies within a few ulp
  of a grid half-point: about 1e-7 per value).
"""

from __future__ import annotations

import numpy as np

DECIMALS = 8
RESOLUTION = 10.0**-DECIMALS  # m, rad or a ratio: the grid of every float segment writes


def dot2(d: np.ndarray, u) -> np.ndarray:
    """(..., 2) @ (2,) as d_x u_x + d_y u_y: elementwise, the same on every CPU."""
    d = np.asarray(d, float)
    return d[..., 0] * float(u[0]) + d[..., 1] * float(u[1])


def heading(dx, dy) -> np.ndarray:
    """(cos θ, sin θ) of θ = arctan2(dy, dx), shape (..., 2), from correctly rounded IEEE
    operations only (the same bits on every CPU); a zero vector has θ = 0, or π when dx is
    -0 (arctan2's convention), so (±1, 0)."""
    dx, dy = np.asarray(dx, float), np.asarray(dy, float)
    m = np.maximum(np.abs(dx), np.abs(dy))
    zero = m == 0
    with np.errstate(invalid="ignore", divide="ignore"):
        x, y = dx / m, dy / m  # scaled to the larger component: no under- or overflow
        r = np.sqrt(x * x + y * y)
        c, s = x / r, y / r
    c = np.where(zero, np.copysign(1.0, dx), c)
    s = np.where(zero, 0.0, s)
    return np.stack([c, s], axis=-1)


def snap(values: np.ndarray) -> np.ndarray:
    """`values` rounded to RESOLUTION (numpy's round: a multiply, rint and a divide, each
    exact in IEEE arithmetic; NaN stays NaN)."""
    return np.round(np.asarray(values, float), DECIMALS) + 0.0  # + 0.0: no negative zero
