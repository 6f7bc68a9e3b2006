"""Arithmetic whose result is the same on every x86-64 CPU (docs/decisions.md, "The same
bytes on any machine").

BLAS kernels (chosen per CPU by OpenBLAS) and numpy's SIMD paths for transcendental
functions may round differently in the last bit. Two rules keep the segment stage's
outputs byte-identical anyway:
- small products are written as elementwise IEEE operations (`dot2`), never BLAS;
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


def snap(values: np.ndarray) -> np.ndarray:
    """`values` rounded to RESOLUTION (numpy's round: a multiply, rint and a divide, each
    exact in IEEE arithmetic; NaN stays NaN)."""
    return np.round(np.asarray(values, float), DECIMALS) + 0.0  # + 0.0: no negative zero
