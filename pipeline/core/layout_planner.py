"""The HLP planner for any layout (the generalised model of `core.layout`): N rows.

The paper plans two rows and names the way to more: "the HLP can be run recursively for row
pairs". This is a direct N-row generalisation of its §8:

1. Candidates per row: the gaps Cg accepts and the obstacles Co accepts, or the best scored
   of each if none is (§8 step 1). Gaps narrower than `min_gap_width` are closed.
2. Paths: one element per row. Cc scores every pair of elements of consecutive rows; a beam
   search keeps the `beam` best partial paths by their summed Cc scores, preferring paths
   whose every pair Cc accepts.
3. Keypoints of the best `top` paths: gaps at their centres, a moved obstacle approached and
   put at the expected new location of Cd's block (§8 step 3); the arm estimated along each
   by Ra and the path with the least arm collision chosen (§8 step 4).

Out-of-distribution awareness: when every gap and obstacle score of a row is the learners'
far-from-data constant (the models' `far`), the row is flagged and planned by the
straight-line rule instead (the obstacle the start-target line runs into, else the gap it
passes through), not by the first element in file order.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.core import arm
from pipeline.core import layout as lay
from pipeline.core.modes import Quirks
from pipeline.core.planner import (
    Element,
    Models,
    Step,
    arm_collisions,
    arm_steps,
    path_segments,
)


@dataclasses.dataclass(frozen=True)
class LayoutPlan:
    """A plan of any layout.

    Attributes:
        decisions, elements: per row 'gap' | 'object' and the chosen Element.
        moved: obstacle indices the plan moves.
        ood_rows: rows planned by the straight-line rule because every score was the
            far-from-data constant.
        alternatives: the element paths the choice was made among (the beam's best `top`),
            the chosen one first.
    """

    steps: tuple[Step, ...]
    decisions: tuple[str, ...]
    elements: tuple[Element, ...]
    moved: tuple[int, ...]
    ood_rows: tuple[int, ...]
    collision: float
    candidate_paths: int
    alternatives: tuple[tuple[Element, ...], ...] = ()


def _accepted(labels, scores, idx) -> np.ndarray:
    if not len(idx):
        return idx
    ok = idx[labels[idx] == 1]
    return ok if len(ok) else idx[[int(np.argmax(scores[idx]))]]


def _far(models, name: str, scores: np.ndarray) -> np.ndarray:
    far = getattr(models, "far", None)
    return far(name, scores) if far is not None else np.zeros(len(scores), bool)


def row_candidates(scene: lay.Layout, models: Models, min_gap_width: float = 0.0):
    """Per row, the candidate Elements and whether the row is out of distribution."""
    gap_f, obj_f = lay.gap_features(scene), lay.object_features(scene)
    gap_labels, gap_scores = models.gaps(gap_f)
    obj_labels, obj_scores = models.objects(obj_f)
    gap_far, obj_far = _far(models, "gap", gap_scores), _far(models, "object", obj_scores)
    out, ood = [], []
    for r in range(scene.rows):
        gaps, obstacles = scene.row_elements(r)
        gaps = gaps[scene.gaps_c[gaps, 2] >= min_gap_width]
        if np.all(gap_far[gaps]) and np.all(obj_far[obstacles]):
            kind, index = lay.line_choice(scene, r)
            rect = scene.gaps_c[index] if kind == "gap" else scene.obstacles_c[index]
            out.append([Element(kind, index, rect)])
            ood.append(r)
            continue
        out.append(
            [
                Element("gap", int(i), scene.gaps_c[i])
                for i in _accepted(gap_labels, gap_scores, gaps)
            ]
            + [
                Element("object", int(i), scene.obstacles_c[i])
                for i in _accepted(obj_labels, obj_scores, obstacles)
            ]
        )
    return out, tuple(ood)


def _pair_scores(scene: lay.Layout, models: Models, a: list[Element], b: list[Element]):
    def split(elems):
        rects = np.array([e.rect_c for e in elems]).reshape(-1, 4)
        obstacle = np.array([e.index if e.kind == "object" else -1 for e in elems], int)
        return rects, obstacle

    (ra, oa), (rb, ob) = split(a), split(b)
    features = lay.path_features(scene, ra, rb, oa, ob)
    labels, scores = models.paths(features.reshape(-1, 4))
    return labels.reshape(len(a), len(b)), scores.reshape(len(a), len(b))


def best_paths(scene: lay.Layout, models: Models, candidates, beam: int) -> list[tuple]:
    """Beam search over rows: (pairs Cc rejects, summed Cc score, elements), best first."""
    paths = [(0, 0.0, (i,)) for i in range(len(candidates[0]))] if candidates else [(0, 0.0, ())]
    for r in range(1, len(candidates)):
        labels, scores = _pair_scores(scene, models, candidates[r - 1], candidates[r])
        grown = [
            (rejected + int(labels[path[-1], j] == 0), total + scores[path[-1], j], (*path, j))
            for rejected, total, path in paths
            for j in range(len(candidates[r]))
        ]
        grown.sort(key=lambda p: (p[0], -p[1]))
        paths = grown[:beam]
    return [(a, b, [candidates[r][i] for r, i in enumerate(path)]) for a, b, path in paths]


def plan_layout(
    scene: lay.Layout,
    models: Models,
    lengths: arm.ArmLengths,
    start_config,
    start_joints: dict[str, np.ndarray],
    quirks: Quirks,
    min_gap_width: float = 0.0,
    beam: int = 8,
    top: int = 4,
) -> LayoutPlan:
    """Plan a reach through any layout (module docstring)."""
    candidates, ood = row_candidates(scene, models, min_gap_width)
    paths = best_paths(scene, models, candidates, beam)[:top]
    occluders = lay.path_occluders(scene)
    free = lay.direction_free(scene) if len(scene.obstacles_c) else np.zeros((0, 8))
    estimated = [
        arm_steps(
            path_segments(scene, models, elems, lambda k: free[k]),
            models,
            lengths,
            start_config,
            start_joints,
            occluders,
            quirks,
        )
        for _, _, elems in paths
    ]
    collisions = (
        arm_collisions([sweeps for _, sweeps in estimated], occluders, quirks)
        if len(paths) > 1
        else np.zeros(1)
    )
    best = int(np.argmin(collisions))
    elements = paths[best][2]
    return LayoutPlan(
        steps=tuple(estimated[best][0]),
        decisions=tuple(e.kind for e in elements),
        elements=tuple(elements),
        moved=tuple(e.index for e in elements if e.kind == "object"),
        ood_rows=ood,
        collision=float(collisions[best]),
        candidate_paths=len(paths),
        alternatives=tuple(
            tuple(paths[k][2]) for k in [best, *(k for k in range(len(paths)) if k != best)]
        ),
    )
