"""Free corridors over the table: can a disc travel from the start to the target between
the obstacles, and along which path?

Pure numpy/scipy on a planar grid (`RESOLUTION`) over the table top: obstacle footprints
(boxes axis-aligned, cylinders as discs) are occupied; the table's edges are not walls (the
robot's hand may pass over them), but the disc's centre stays over the table. The
clearance of a cell is its distance to the nearest occupied cell (scipy's Euclidean
distance transform); a corridor of width w exists when the start and the target cells are
connected through cells of clearance >= w / 2.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import csgraph, csr_matrix

RESOLUTION = 0.005  # m, grid cell


def _grid(rects: np.ndarray, cylinders: np.ndarray, table: tuple[float, float]):
    """(clearance (ny, nx) [m], x centres (nx,), y centres (ny,)) over the table top."""
    width, depth = table
    xs = np.arange(-width / 2 + RESOLUTION / 2, width / 2, RESOLUTION)
    ys = np.arange(RESOLUTION / 2, depth, RESOLUTION)
    gx, gy = np.meshgrid(xs, ys)
    occupied = np.zeros(gx.shape, bool)
    for (x, y, w, d), round_ in zip(rects, cylinders, strict=True):
        if round_:
            occupied |= np.hypot(gx - x, gy - y) <= w / 2
        else:
            occupied |= (np.abs(gx - x) <= w / 2) & (np.abs(gy - y) <= d / 2)
    if not occupied.any():
        return np.full(gx.shape, np.inf), xs, ys
    return ndimage.distance_transform_edt(~occupied) * RESOLUTION, xs, ys


def _cell(xs: np.ndarray, ys: np.ndarray, point) -> tuple[int, int]:
    """(row, column) of the cell holding `point` (x, y), clipped onto the grid."""
    col = int(np.clip(np.searchsorted(xs, point[0]), 0, len(xs) - 1))
    row = int(np.clip(np.searchsorted(ys, point[1]), 0, len(ys) - 1))
    return row, col


def corridor_width(rects, cylinders, table, start, target) -> float:
    """The widest disc [m] whose centre travels from `start` to `target` (x, y) [m] over the
    table without overlapping an obstacle (rects: (n, 4) centre x, y, width, depth;
    cylinders: (n,) bool). The target's own footprint is not an obstacle. inf when nothing
    stands anywhere."""
    clearance, xs, ys = _grid(np.asarray(rects, float).reshape(-1, 4), cylinders, table)
    if np.isinf(clearance).all():
        return float("inf")
    a, b = _cell(xs, ys, start), _cell(xs, ys, target)
    # The bottleneck of the best path: the largest r with a and b connected in clearance > r.
    levels = np.unique(clearance)
    lo, hi = 0, int(np.searchsorted(levels, min(clearance[a], clearance[b]), side="right"))
    while hi - lo > 1:  # invariant: connected at levels[lo] (or below every level), not at hi
        mid = (lo + hi) // 2
        labels, _ = ndimage.label(clearance >= levels[mid])
        if labels[a] and labels[a] == labels[b]:
            lo = mid
        else:
            hi = mid
    return float(2 * levels[lo]) if clearance[a] > 0 and clearance[b] > 0 else 0.0


def corridor_path(rects, cylinders, table, start, target, radius: float):
    """A path (k, 2) [m] from `start` to `target` through cells of clearance >= `radius`,
    keeping to the middle of the corridor, simplified to its turning points (at most 1 cm
    off the grid path); None when no such corridor exists."""
    clearance, xs, ys = _grid(np.asarray(rects, float).reshape(-1, 4), cylinders, table)
    free = clearance >= radius
    a, b = _cell(xs, ys, start), _cell(xs, ys, target)
    if not (free[a] and free[b]):
        return None
    ny, nx = free.shape
    index = np.arange(ny * nx).reshape(ny, nx)
    flat_cost = (1.0 + 0.05 / np.clip(clearance, 1e-3, 1.0)).ravel()  # keep to the middle
    rows, cols, weights = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r, c = np.meshgrid(
            np.arange(ny - dr), np.arange(max(0, -dc), nx - max(0, dc)), indexing="ij"
        )
        both = free[r, c] & free[r + dr, c + dc]
        i, j = index[r, c][both], index[r + dr, c + dc][both]
        rows.append(i)
        cols.append(j)
        weights.append(np.hypot(dr, dc) * RESOLUTION * 0.5 * (flat_cost[i] + flat_cost[j]))
    graph = csr_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(ny * nx, ny * nx),
    )
    _, previous = csgraph.dijkstra(
        graph, directed=False, indices=index[a], return_predecessors=True
    )
    if previous[index[b]] < 0 and index[a] != index[b]:
        return None
    node, chain = index[b], [index[b]]
    while node != index[a]:
        node = previous[node]
        chain.append(node)
    cells = np.array(chain[::-1])
    path = np.column_stack([xs[cells % nx], ys[cells // nx]])
    path[0], path[-1] = start, target
    return _simplify(path, 0.01)


def _simplify(path: np.ndarray, tolerance: float) -> np.ndarray:
    """Ramer-Douglas-Peucker: the fewest points of `path` (k, 2) within `tolerance` [m]."""
    keep = np.zeros(len(path), bool)
    keep[[0, -1]] = True
    stack = [(0, len(path) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        seg = path[j] - path[i]
        rel = path[i + 1 : j] - path[i]
        norm = np.hypot(*seg)
        dist = (
            np.abs(seg[0] * rel[:, 1] - seg[1] * rel[:, 0]) / norm
            if norm
            else np.hypot(rel[:, 0], rel[:, 1])
        )
        k = int(np.argmax(dist))
        if dist[k] > tolerance:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return path[keep]
