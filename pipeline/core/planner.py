"""The HLP planner (hlp-reference.md §8): scene + trained models in, high-level plan out.

Pure: the models come in through the `Models` protocol (the train stage adapts its
scikit-learn models to it). Works for any two-row scene (any number of obstacles per row).
Planar (x, y) = Unity (x, z), metres, radians.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol

import numpy as np

from pipeline.core import arm
from pipeline.core import geometry as g
from pipeline.core import selection as sel
from pipeline.core import taskspace as ts
from pipeline.core.modes import Quirks

SAFETY = 0.2  # sideways shift of axis-block new locations (§8 step 3)
LINK_BAND = ts.HAND_WIDTH / 2


class Models(Protocol):
    """What the planner asks of the five learners."""

    def gaps(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cg: (labels 0/1, positive-class scores) of gap features (k, 5)."""

    def objects(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Co: (labels, scores) of object features (k, 7)."""

    def paths(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cc: (labels, scores) of path features (k, 4)."""

    def direction(self, free: np.ndarray, hand_dir: str, target_dir: str) -> str:
        """Cd: the block an obstacle is moved to."""

    def arm(self, config: np.ndarray, dist: np.ndarray, direction: str) -> np.ndarray:
        """Ra: next (theta_sh, theta_el) from the current one, displacement / L, direction."""


@dataclasses.dataclass(frozen=True)
class Element:
    """A candidate of a row: a gap or an obstacle."""

    kind: str  # gap | object
    index: int  # index into scene.gaps_bl or scene.obstacles_c
    rect_c: np.ndarray


@dataclasses.dataclass(frozen=True)
class Step:
    """One segment of a plan: from a start rectangle to an end rectangle."""

    action: str  # gap | object (approach) | new_location (move) | target
    label: str  # 'gap 4', an obstacle name, 'new location', 'Target'
    start_c: np.ndarray
    end_c: np.ndarray
    end_is_object: bool
    direction: str  # dir8 of the segment
    config: np.ndarray  # estimated (theta_sh, theta_el) at the end
    joints: dict[str, np.ndarray]  # estimated neck, shoulder, elbow, hand at the end
    moved_to: str | None = None  # Cd's block, for an object step


@dataclasses.dataclass(frozen=True)
class Plan:
    """The high-level plan and what the evaluation needs of the planner's decisions."""

    steps: tuple[Step, ...]
    collision: float  # total arm collision of the chosen path (0 if it was the only one)
    decisions: tuple[str, str]  # per row: gap | object
    elements: tuple[Element, Element]  # the chosen element per row
    gap_labels: np.ndarray  # raw Cg output per gap (before the forced fallback)
    object_labels: np.ndarray  # raw Co output per obstacle
    candidate_paths: int
    path_collisions: tuple[float, ...]
    candidates: tuple[tuple[Element, Element], ...] = ()  # every candidate path, in order
    candidate_features: np.ndarray | None = None  # (candidates, len(selection.FEATURES))


def new_location(rect_bl: np.ndarray, block: str, alpha: float = g.ALPHA) -> np.ndarray:
    """Expected new location of a moved obstacle (§8 step 3), C rectangle of block size."""
    x, y, w, h = rect_bl
    rects = {
        "FF": (x - SAFETY * w, y + h, w, alpha * h),
        "BB": (x - SAFETY * w, y - alpha * h, w, alpha * h),
        "LL": (x - alpha * w, y + SAFETY * h, alpha * w, h),
        "RR": (x + w, y + SAFETY * h, alpha * w, h),
        "FR": (x + w, y + h, alpha * w, alpha * h),
        "FL": (x - alpha * w, y + h, alpha * w, alpha * h),
        "BR": (x + w, y - alpha * h, alpha * w, alpha * h),
        "BL": (x - alpha * w, y - alpha * h, alpha * w, alpha * h),
    }
    bx, by, bw, bh = rects[block]
    return np.array([bx + bw / 2, by + bh / 2, bw, bh])


def _candidates(labels, scores, rows, row: int, open_=None) -> np.ndarray:
    """Accepted indices of one row, or the best-scored one if none is (§8 step 1); only
    elements with `open_` (default: all) are candidates."""
    idx = np.flatnonzero((rows == row) & (True if open_ is None else open_))
    if len(idx) == 0:
        return idx
    accepted = idx[labels[idx] == 1]
    return accepted if len(accepted) else idx[[int(np.argmax(scores[idx]))]]


def plan(
    scene: ts.Scene,
    models: Models,
    lengths: arm.ArmLengths,
    start_config,
    start_joints: dict[str, np.ndarray],
    quirks: Quirks,
    min_gap_width: float = 0.0,
    selector: sel.Selector | None = None,
) -> Plan:
    """Plan a reach (§8): candidates, path classification, keypoints, arm, selection.

    Gaps narrower than `min_gap_width` [m] are closed (never candidates): a robot's scene
    abstraction for a hand wider than a person's; the learned models are unchanged. The
    path with the least arm collision is chosen (§8 step 4), or `selector`'s best.
    """
    gap_labels, gap_scores = models.gaps(ts.gap_features(scene))
    obj_labels, obj_scores = models.objects(ts.object_features(scene))
    gaps_c = ts.gaps_c(scene)
    open_gaps = gaps_c[:, 2] >= min_gap_width
    rows = []
    for r in (0, 1):
        gaps = _candidates(gap_labels, gap_scores, scene.gap_row, r, open_gaps)
        objs = _candidates(obj_labels, obj_scores, scene.obstacle_row, r)
        rows.append(
            [Element("gap", int(i), gaps_c[i]) for i in gaps]
            + [Element("object", int(i), scene.obstacles_c[i]) for i in objs]
        )
    first, second = rows
    is_obj = [np.array([e.kind == "object" for e in row]) for row in rows]
    normaliser = ts.TABLE_WIDTH if quirks.consistent_test_features else ts.DIAG_T
    features = ts.path_features(
        scene,
        np.array([e.rect_c for e in first]),
        np.array([e.rect_c for e in second]),
        is_obj[0],
        is_obj[1],
        normaliser,
        walls_as_bl=quirks.walls_as_bl,
        perpendicular=quirks.perpendicular_band,
        exact_removal=quirks.exact_rect_removal,
    )
    labels, scores = models.paths(features.reshape(-1, 4))
    labels = labels.reshape(len(first), len(second))
    scores = scores.reshape(len(first), len(second))
    if not labels.any():
        top = np.argsort(-scores, axis=None, kind="stable")[:2]
        labels.flat[top] = 1
    pairs = [(i, j) for j in range(len(second)) for i in range(len(first)) if labels[i, j]]
    test_time = not quirks.consistent_test_features

    def free_of(k):
        return ts.direction_free(scene, k, test_time=test_time)

    paths = [path_segments(scene, models, (first[i], second[j]), free_of) for i, j in pairs]
    occluders = ts.path_occluders(scene, quirks.walls_as_bl)
    estimated = [
        _arm_along(
            path,
            models,
            lengths,
            start_config,
            start_joints,
            occluders,
            quirks,
            with_collision=len(paths) > 1,
        )
        for path in paths
    ]
    collisions = [c for _, c in estimated]
    candidates = tuple((first[i], second[j]) for i, j in pairs)
    features = sel.candidate_features(
        candidates,
        gap_scores,
        obj_scores,
        scene.gap_row,
        scene.obstacle_row,
        np.array([scores[i, j] for i, j in pairs]),
        collisions,
        float(scene.start[0]),
    )
    best = sel.choose(features, collisions, selector)
    i, j = pairs[best]
    return Plan(
        steps=tuple(estimated[best][0]),
        collision=collisions[best],
        decisions=(first[i].kind, second[j].kind),
        elements=(first[i], second[j]),
        gap_labels=np.asarray(gap_labels),
        object_labels=np.asarray(obj_labels),
        candidate_paths=len(paths),
        path_collisions=tuple(collisions),
        candidates=candidates,
        candidate_features=features,
    )


def path_segments(scene, models: Models, elements, free_of) -> list[tuple]:
    """The segments of one candidate path, new locations inserted (§8 step 3): per segment
    (action, label, start_c, end_c, end_is_object, moved_to). `scene` is a two-row or a
    general scene (start, target and obstacle rectangles, names); `free_of(k)` the
    direction-block free fractions (8,) of obstacle k."""
    target_corner = scene.target_bl[:2]
    segments = []
    start_c = np.array([*scene.start, 0.0, 0.0])
    hand = scene.start
    for e in elements:
        if e.kind == "gap":
            segments.append(("gap", f"gap {e.index + 1}", start_c, e.rect_c, False, None))
            start_c, hand = e.rect_c, e.rect_c[:2]
            continue
        bl = scene.obstacles_bl[e.index]
        hand_dir = g.dir8(hand, bl[:2]) or "none"
        target_dir = g.dir8(bl[:2], target_corner) or "none"
        block = models.direction(free_of(e.index), hand_dir, target_dir)
        new_c = new_location(bl, block)
        segments.append(("object", scene.names[e.index], start_c, e.rect_c, True, block))
        segments.append(("new_location", "new location", e.rect_c, new_c, False, None))
        start_c, hand = new_c, new_c[:2]
    segments.append(("target", "Target", start_c, scene.target_c, False, None))
    return segments


def _arm_along(
    segments,
    models: Models,
    lengths: arm.ArmLengths,
    config,
    joints,
    occluders: np.ndarray,
    quirks: Quirks,
    with_collision: bool,
):
    """Estimated configurations and joints per segment and the path's arm collision."""
    steps, sweeps = arm_steps(segments, models, lengths, config, joints, occluders, quirks)
    total = arm_collision(sweeps, occluders, quirks) if with_collision else 0.0
    return steps, total


def arm_steps(
    segments,
    models: Models,
    lengths: arm.ArmLengths,
    config,
    joints,
    occluders: np.ndarray,
    quirks: Quirks,
):
    """(steps, sweeps): the estimated configuration and joints per segment, and per segment
    the link sweep (old joints, new joints, which occluders count) for `arm_collision`.

    Occluders are removed cumulatively along the path (an object stops being an obstacle
    from the segment that approaches it on).
    """
    config = np.asarray(config, float)
    joints = {k: np.asarray(v, float) for k, v in joints.items()}
    include = np.ones(len(occluders), bool)
    steps, sweeps = [], []
    start_is_object = False
    for action, label, start_c, end_c, end_is_object, moved_to in segments:
        direction = g.dir8(start_c[:2], end_c[:2]) or "none"
        dist = (end_c[:2] - start_c[:2]) / lengths.total
        new_config = np.asarray(models.arm(config, dist, direction), float)
        new_joints = arm.forward_kinematics(end_c[:2], new_config, lengths)
        for rect, flag in ((start_c, start_is_object), (end_c, end_is_object)):
            if flag:
                include &= ~g.same_rect(occluders, rect, quirks.exact_rect_removal)
        sweeps.append((joints, new_joints, include.copy()))
        steps.append(
            Step(
                action,
                label,
                start_c,
                end_c,
                end_is_object,
                direction,
                new_config,
                new_joints,
                moved_to,
            )
        )
        config, joints = new_config, new_joints
        start_is_object = end_is_object
    return steps, sweeps


LINKS = (("neck", "shoulder"), ("shoulder", "elbow"), ("elbow", "hand"))


def arm_collision(sweeps, occluders_c: np.ndarray, quirks: Quirks) -> float:
    """Sweep of the three links from old to new joints, summed over segments (§8 step 4).

    Args:
        sweeps: per segment (old joints, new joints, which occluders count).

    Each link is swept along its motion: angle min(atan2 of its two ends' motions) (the
    reference, Q9) or the angle of their mean motion, band 0.025 m behind and
    0.025 m + the largest end motion ahead.
    """
    if len(occluders_c) == 0 or not sweeps:
        return 0.0
    return float(_link_sweeps(sweeps, occluders_c, quirks).sum())


def arm_collisions(paths_sweeps: list, occluders_c: np.ndarray, quirks: Quirks) -> np.ndarray:
    """`arm_collision` of several paths' sweeps in one batched lso call, shape (paths,)."""
    counts = [len(s) * len(LINKS) for s in paths_sweeps]
    if len(occluders_c) == 0 or not sum(counts):
        return np.zeros(len(paths_sweeps))
    values = _link_sweeps([s for sweeps in paths_sweeps for s in sweeps], occluders_c, quirks)
    ends = np.cumsum(counts)
    return np.array([values[e - c : e].sum() for c, e in zip(counts, ends, strict=True)])


def _link_sweeps(sweeps, occluders_c: np.ndarray, quirks: Quirks) -> np.ndarray:
    """lso of every link sweep of `sweeps`, shape (segments * 3,)."""
    p_i, p_f, theta, r_end, include = [], [], [], [], []
    for old, new, keep in sweeps:
        for a, b in LINKS:
            da, db = new[a] - old[a], new[b] - old[b]
            if quirks.mean_sweep_direction:
                m = (da + db) / 2
                theta.append(np.arctan2(m[1], m[0]))
            else:
                theta.append(min(np.arctan2(da[1], da[0]), np.arctan2(db[1], db[0])))
            r_end.append(LINK_BAND + max(np.hypot(*da), np.hypot(*db)))
            p_i.append(old[a])
            p_f.append(old[b])
            include.append(keep)
    return g.lso_batch(
        np.array(p_i),
        np.array(p_f),
        LINK_BAND,
        np.array(r_end),
        occluders_c,
        np.array(theta),
        flip=True,
        include=np.array(include),
    )
