"""Segmentation of a demonstration of any layout in the generalised model (`core.layout`),
and its learner examples.

Per found row, the decision comes from the interaction log and the tracks: the row is an
*object* row when the person moved one of its obstacles before reaching the target (every
moved obstacle is kept: `moved`), its element the first of them to move; otherwise a *gap*
row, its element the gap the hand passed where its path crossed the row's line. Keypoints as
in the paper (§5.8): the start, per row the gap crossing or an obstacle's approach and end of
move, the target. A row beside the target that the hand stops short of is crossed where the
hand is at the goal. Pure numpy.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.core import arm
from pipeline.core import examples as ex
from pipeline.core import geometry as g
from pipeline.core import layout as lay
from pipeline.core.segmentation import (
    ARM_PARTS,
    MOVE_TYPES,
    TARGET,
    Event,
    Keypoint,
    Rejected,
    motion_period,
)


@dataclasses.dataclass(frozen=True)
class LayoutInput:
    """One demonstration of any layout: planar tracks (n, 2) [m], the generalised scene,
    object tracks (name -> (m, 2)) and the interaction log."""

    hand: np.ndarray
    elbow: np.ndarray
    shoulder: np.ndarray
    time: np.ndarray
    scene: lay.Layout
    objects: dict[str, np.ndarray]
    log: tuple[Event, ...]


@dataclasses.dataclass(frozen=True)
class LayoutSegmentation:
    """The qualitative representation of one demonstration in the generalised model.

    Attributes:
        decisions: per row 'gap' | 'object'; elements: per row the gap index or obstacle
            index (into the scene's gaps / obstacles).
        moved: every obstacle moved before the goal (indices, by time of motion).
        through_obstacle: rows whose gap was the nearest one because the hand crossed the
            row over an obstacle it did not move.
    """

    goal: int
    lengths: arm.ArmLengths
    decisions: tuple[str, ...]
    elements: tuple[int, ...]
    moved: tuple[int, ...]
    periods: dict[str, tuple[int, int]]
    through_obstacle: tuple[int, ...]
    keypoints: tuple[Keypoint, ...]


def _moved(inp: LayoutInput, goal: int, planar: bool) -> tuple[list[int], dict]:
    """Obstacles the person moved (a pick or push in the log, and a motion period that
    starts before the goal), by the start of their motion; and every motion period."""
    names = inp.scene.names
    logged = {e.obj for e in inp.log if e.kind in MOVE_TYPES and e.dominant in ARM_PARTS}
    periods = {}
    for name in sorted(logged | {TARGET}):
        track = inp.objects.get(name)
        if track is None:
            continue
        period = motion_period(track, planar)
        if period is not None:
            periods[name] = period
    moved = [n for n in names if n in logged and n in periods and periods[n][0] <= goal]
    moved.sort(key=lambda n: periods[n][0])
    return [names.index(n) for n in moved], periods


def _crossing(inp: LayoutInput, goal: int, depth: float) -> int:
    """The first sample of the go trajectory at which the hand reaches a row's line; for a
    row beside the target that the hand stops short of, the goal (the hand at the target)."""
    v = inp.scene.reach.to_reach(inp.hand[: goal + 1])[:, 1]
    ahead = np.flatnonzero(v >= depth)
    return int(ahead[0]) if len(ahead) else goal


def _gap_at(scene: lay.Layout, row: int, u: float) -> tuple[int, bool]:
    """The row's gap holding lateral position u, or the nearest (True: over an obstacle)."""
    gaps = np.flatnonzero(scene.gap_row == row)
    if not len(gaps):
        raise Rejected("row_without_gap", f"row {row + 1} has no gap and no moved obstacle")
    lo, hi = scene.gap_u[gaps, 0], scene.gap_u[gaps, 1]
    inside = np.flatnonzero((lo <= u) & (u <= hi))
    if len(inside):
        return int(gaps[inside[0]]), False
    distance = np.maximum(lo - u, u - hi)
    return int(gaps[int(np.argmin(distance))]), True


def _direction(p0, p1) -> str:
    return g.dir8(p0, p1) or "none"


def segment(inp: LayoutInput, planar_motion: bool = True) -> LayoutSegmentation:
    """Segment one demonstration (module docstring); Rejected with a reason otherwise."""
    hand, scene = inp.hand, inp.scene
    if len(hand) < 3:
        raise Rejected("short_track", f"{len(hand)} samples: too short to segment")
    if TARGET not in inp.objects:
        raise Rejected("missing_object", "the Target has no track")
    lengths = arm.link_lengths(hand, inp.elbow, inp.shoulder)
    config = arm.configuration(hand, inp.elbow, inp.shoulder, arm.neck(inp.shoulder, inp.elbow))
    total = lengths.total
    goal = int(np.argmin(np.sum((hand - scene.target) ** 2, axis=1)))
    moved, periods = _moved(inp, goal, planar_motion)
    decisions, elements, over = [], [], []
    keypoints = [Keypoint("start", 0, "", 0, config[0], "--", np.zeros(2))]
    prev = hand[0]
    for r in range(scene.rows):
        in_row = [k for k in moved if scene.row_of[k] == r]
        if in_row:
            k = in_row[0]
            name = scene.names[k]
            t_a, t_b = periods[name]
            t_a, t_b = max(t_a, 0), min(max(t_b, t_a), len(hand) - 1)
            keypoints.append(
                Keypoint(
                    "approach",
                    r + 1,
                    name,
                    t_a,
                    config[t_a],
                    _direction(prev, hand[t_a]),
                    (hand[t_a] - prev) / total,
                )
            )
            keypoints.append(
                Keypoint(
                    "end_of_move",
                    r + 1,
                    name,
                    t_b,
                    config[t_b],
                    _direction(hand[t_a], hand[t_b]),
                    (hand[t_b] - hand[t_a]) / total,
                )
            )
            prev = hand[t_b]
            decisions.append("object")
            elements.append(k)
            continue
        t = _crossing(inp, goal, scene.row_v[r])
        gap, through = _gap_at(scene, r, scene.reach.to_reach(hand[t])[0])
        if through:
            over.append(r)
        keypoints.append(
            Keypoint(
                "gap",
                r + 1,
                f"gap {gap + 1}",
                t,
                config[t],
                _direction(prev, hand[t]),
                (hand[t] - prev) / total,
            )
        )
        prev = hand[t]
        decisions.append("gap")
        elements.append(gap)
    t_target = min(periods[TARGET][0], goal) if TARGET in periods else goal
    t_target = max(t_target, 0)
    keypoints.append(
        Keypoint(
            "target",
            scene.rows + 1,
            TARGET,
            t_target,
            config[t_target],
            _direction(prev, hand[t_target]),
            (hand[goal] - prev) / total,
        )
    )
    return LayoutSegmentation(
        goal=goal,
        lengths=lengths,
        decisions=tuple(decisions),
        elements=tuple(elements),
        moved=tuple(moved),
        periods=periods,
        through_obstacle=tuple(over),
        keypoints=tuple(keypoints),
    )


# ---- examples ------------------------------------------------------------------------------


def gap_examples(seg: LayoutSegmentation, scene: lay.Layout):
    """Cg: (features (m, 5), labels (m,)) of every gap, 1 for the gaps the person went
    through; None when no row was a gap row."""
    if "gap" not in seg.decisions or not len(scene.gaps_c):
        return None
    labels = np.zeros(len(scene.gaps_c), np.int8)
    for d, e in zip(seg.decisions, seg.elements, strict=True):
        if d == "gap":
            labels[e] = 1
    return lay.gap_features(scene), labels


def object_examples(seg: LayoutSegmentation, scene: lay.Layout):
    """Co: (indices, features, labels) of the row obstacles, 1 for the moved ones; None when
    nothing was moved."""
    rows = np.flatnonzero(scene.row_of >= 0)
    if not seg.moved or not len(rows):
        return None
    labels = np.array([int(k in seg.moved) for k in rows], np.int8)
    return rows, lay.object_features(scene)[rows], labels


def direction_examples(seg: LayoutSegmentation, scene: lay.Layout, final_positions: dict):
    """Cd: one example per row obstacle moved (corrected mode's labels: the nearest block
    when the final position overlaps none)."""
    out = []
    for r, (d, k) in enumerate(zip(seg.decisions, seg.elements, strict=True)):
        if d != "object":
            continue
        name = scene.names[k]
        approach = next(p for p in seg.keypoints if p.kind == "approach" and p.row == r + 1)
        free = lay.direction_free(scene, k)
        out.append(
            ex.direction_example(scene, k, final_positions[name], approach.direction, free, True)
        )
    return out


def path_examples(seg: LayoutSegmentation, scene: lay.Layout):
    """Cc: per pair of consecutive rows, (features (n1, n2, 4), labels (n1, n2)) with the
    person's pair labelled 1."""
    out = []
    for r in range(scene.rows - 1):
        a_rects, a_obs = lay.row_candidates(scene, r)
        b_rects, b_obs = lay.row_candidates(scene, r + 1)
        features = lay.path_features(scene, a_rects, b_rects, a_obs, b_obs)
        labels = np.zeros((len(a_rects), len(b_rects)), np.int8)
        labels[_position(scene, r, seg, a_obs), _position(scene, r + 1, seg, b_obs)] = 1
        out.append((features, labels))
    return out


def _position(scene: lay.Layout, row: int, seg: LayoutSegmentation, obstacle_of) -> int:
    """The person's element of a row as a position in `row_candidates`' order."""
    kind, index = seg.decisions[row], seg.elements[row]
    if kind == "object":
        return int(np.flatnonzero(obstacle_of == index)[0])
    gaps = np.flatnonzero(scene.gap_row == row)
    return int(np.flatnonzero(gaps == index)[0])


def arm_examples(seg: LayoutSegmentation):
    """Ra: per keypoint transition, (current config, displacement / L, direction, next)."""
    kps = seg.keypoints
    current = np.array([k.config for k in kps[:-1]])
    dist = np.array([k.displacement for k in kps[1:]])
    direction = [k.direction for k in kps[1:]]
    nxt = np.array([k.config for k in kps[1:]])
    return current, dist, direction, nxt
