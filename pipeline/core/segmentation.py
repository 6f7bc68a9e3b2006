"""Segmentation of one demonstration into the qualitative representation (docs/algorithm.md
§5): go trajectory, gap flags, the per-row decision from the interaction log, object motion
periods, rejection filters, keypoints with arm configurations, approach directions and
displacements. Pure: arrays and small records in, a `Segmentation` out.

Indices are 0-based samples (MATLAB sample number - 1). Planar (x, y) = Unity (x, z).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.core import arm
from pipeline.core import geometry as g
from pipeline.core.modes import Quirks
from pipeline.core.taskspace import Scene

POS_CHANGE_TOL = 1e-3  # m per sample, object motion detection (§2)
TARGET = "Target"
MOVE_TYPES = ("PickedUp", "Pushed")
ARM_PARTS = frozenset({"Hand", "HandToWrist", "WristToElbow"})
BACKOFF = 20  # samples, when a segment start falls after its contact (Q48)


class Rejected(Exception):
    """The trial is not segmented; `code` classifies why, the message says so."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


@dataclasses.dataclass(frozen=True)
class Event:
    """One interaction log row."""

    start_time: float
    end_time: float | None
    dominant: str
    obj: str
    kind: str


@dataclasses.dataclass(frozen=True)
class TrialInput:
    """One demonstration: planar tracks (n, 2) [m], the scene, object tracks and the log.

    Attributes:
        time: VR time of each sample [s], shape (n,).
        objects: name -> (m, 2) planar positions over the object's own rows (m is n or n-1).
        log: the interaction log, in file order.
    """

    hand: np.ndarray
    elbow: np.ndarray
    shoulder: np.ndarray
    time: np.ndarray
    scene: Scene
    objects: dict[str, np.ndarray]
    log: tuple[Event, ...]


@dataclasses.dataclass(frozen=True)
class Keypoint:
    """A key configuration (§5.8)."""

    kind: str  # start | gap | approach | end_of_move | target
    row: int  # 0 for the start, 1 or 2 for a row, 3 for the target
    element: str  # '' | 'gap 4' | obstacle name | 'Target'
    sample: int
    config: np.ndarray  # (theta_sh, theta_el) [rad]
    direction: str  # '--' for the start, else a dir8 label
    displacement: np.ndarray  # (dx, dy) / L since the previous keypoint


@dataclasses.dataclass(frozen=True)
class Segmentation:
    """The qualitative representation of one demonstration."""

    goal: int  # sample closest to the target
    lengths: arm.ArmLengths
    gap_flags: np.ndarray  # (8,) raw go-trajectory gap flags (§5.4), int
    interaction: tuple[int, int]  # per row: 1 moved an object, 0 went through a gap
    moved: tuple[str, ...]  # first picked/pushed obstacle per interacting row, log order
    pick_push: tuple[Event, ...]  # kept obstacle events, then all Target events
    periods: dict[str, tuple[int, int]]  # object -> motion period (first, last sample)
    selected_gaps: tuple[int, int]  # gap id (1..8) used per row, 0 where the row is an object
    keypoints: tuple[Keypoint, ...]
    moved_by_arm: tuple[str | None, str | None]  # per row, first arm-moved obstacle
    moved_by_geometry: tuple[str | None, str | None]  # per row, obstacle displaced most

    @property
    def labels_gap(self) -> np.ndarray:
        """Gap flags with the rows that moved an object zeroed (§6.1)."""
        flags = self.gap_flags.copy()
        for row in (0, 1):
            if self.interaction[row]:
                flags[4 * row : 4 * row + 4] = 0
        return flags


def named_row(name: str) -> int:
    """The row (1 near, 2 far) the dataset's naming gives an obstacle: a "-1" suffix marks
    the far one (docs/algorithm.md §1.2)."""
    return 2 if name.endswith("-1") else 1


def interaction_decision(log: tuple[Event, ...]):
    """The per-row decision from the log (§5.5): flags, moved names, pick_push_info."""
    kept = [e for e in log if e.kind in MOVE_TYPES]
    target_rows = [e for e in kept if e.obj == TARGET]
    first: dict[str, Event] = {}
    for e in kept:
        if e.obj != TARGET and e.obj not in first:
            first[e.obj] = e
    chosen = []
    for row in (1, 2):
        events = [e for e in first.values() if named_row(e.obj) == row]
        if events:
            chosen.append(min(events, key=lambda e: e.start_time))  # first on ties
    chosen.sort(key=lambda e: kept.index(e))
    flags = tuple(int(any(named_row(e.obj) == r for e in chosen)) for r in (1, 2))
    return flags, tuple(e.obj for e in chosen), tuple(chosen + target_rows)


def motion_period(track: np.ndarray, planar: bool) -> tuple[int, int] | None:
    """(first, last) sample of an object's motion (§5.6), or None if it never moves.

    Per-sample displacement above POS_CHANGE_TOL: of x alone (reference, Q16) or planar.
    """
    d = np.diff(track, axis=0)
    step = np.hypot(d[:, 0], d[:, 1]) if planar else np.abs(d[:, 0])
    moving = np.flatnonzero(step > POS_CHANGE_TOL)
    if len(moving) == 0:
        return None
    return int(moving[0]) - 1, int(moving[-1]) + 1


def matlab_round2(v: np.ndarray) -> np.ndarray:
    """Round to 0.01 half away from zero, as MATLAB does (Q21)."""
    v = np.asarray(v, dtype=np.float64)
    return np.sign(v) * np.floor(np.abs(v * 100) + 0.5) / 100


def _inside_open(points: np.ndarray, rect_bl: np.ndarray) -> np.ndarray:
    x, y = points[:, 0], points[:, 1]
    return (
        (x > rect_bl[0])
        & (x < rect_bl[0] + rect_bl[2])
        & (y > rect_bl[1])
        & (y < rect_bl[1] + rect_bl[3])
    )


def _direction(p0, p1, where: str) -> str:
    label = g.dir8(p0, p1)
    if label is None:
        raise Rejected("zero_displacement", f"no net displacement for the {where} direction")
    return label


def segment_trial(inp: TrialInput, quirks: Quirks) -> Segmentation:
    """Segment one demonstration (§5); raise Rejected with a reason where it cannot be."""
    hand, elbow, shoulder = inp.hand, inp.elbow, inp.shoulder
    n = len(hand)
    if n < 3:
        raise Rejected("short_track", f"{n} samples: too short to segment")
    scene = inp.scene
    lengths = arm.link_lengths(hand, elbow, shoulder)
    neck = arm.neck(shoulder, elbow)
    config = arm.configuration(hand, elbow, shoulder, neck)
    L = lengths.total

    goal = int(np.argmin(np.sum((hand - scene.target_c[:2]) ** 2, axis=1)))
    go = hand[: goal + 1]
    gap_flags = np.array([int(_inside_open(go, r).any()) for r in scene.gaps_bl])

    flags, moved, pick_push = interaction_decision(inp.log)
    periods = _checked_periods(inp, pick_push, flags, quirks)
    sel = _selected_gaps(gap_flags, flags)
    keypoints, gap_time, last_end, prev = _row_keypoints(
        inp, flags, moved, periods, sel, goal, config, L
    )
    t_target = min(periods[TARGET][0], goal)
    start = gap_time if flags[1] == 0 else last_end
    keypoints.append(
        Keypoint(
            "target",
            3,
            TARGET,
            t_target,
            config[t_target],
            _direction(hand[start], hand[t_target], "target"),
            (hand[goal] - prev) / L,
        )
    )
    return Segmentation(
        goal=goal,
        lengths=lengths,
        gap_flags=gap_flags,
        interaction=flags,
        moved=moved,
        pick_push=pick_push,
        periods=periods,
        selected_gaps=tuple(sel[r] if flags[r] == 0 else 0 for r in (0, 1)),
        keypoints=tuple(keypoints),
        moved_by_arm=_moved_by_arm(inp.log),
        moved_by_geometry=_moved_by_geometry(inp, goal),
    )


def _checked_periods(inp: TrialInput, pick_push, flags, quirks: Quirks) -> dict:
    """Motion periods of the objects the log names (§5.6), then the §5.7 filters in order."""
    periods: dict[str, tuple[int, int]] = {}
    for name in sorted({e.obj for e in pick_push}):
        track = inp.objects.get(name)
        if track is None:
            raise Rejected("missing_object", f"log names '{name}' but it has no track")
        period = motion_period(track, quirks.planar_motion)
        if period is not None:
            periods[name] = period
    # §5.7 filters, in order.
    if flags == (1, 1) and len(periods) < 3:
        raise Rejected("two_rows_few_moved", "both rows interacted but fewer than 3 objects moved")
    if TARGET not in periods:
        raise Rejected("target_not_moved", "the Target has no motion period")
    if sum(flags) > 0 and len(periods) < 2:
        raise Rejected("flagged_not_moved", "an object is flagged but fewer than 2 objects moved")
    for name, (a, _) in periods.items():
        if a < 0:
            raise Rejected("period_before_start", f"'{name}' moves from the first sample")

    return periods


def _row_keypoints(inp: TrialInput, flags, moved, periods, sel, goal, config, L):
    """Keypoints of the start and of each row (§5.8): a gap's entry, or an object's
    approach and end of move; with the last gap time, last end of move and hand position."""
    hand, scene = inp.hand, inp.scene
    go = hand[: goal + 1]
    obj_times = {named_row(m): periods[m] for m in moved if m in periods}
    obj_index = {named_row(m): scene.names.index(m) for m in moved}
    keypoints = [Keypoint("start", 0, "", 0, config[0], "--", np.zeros(2))]
    prev = hand[0]
    gap_time = None
    last_end = None
    rounded = None
    for row in (1, 2):
        if flags[row - 1] == 0:
            gid = sel[row - 1]
            if not (4 * (row - 1) < gid <= 4 * row):
                raise Rejected("gap_row_without_gap", f"row {row} went through no gap of its own")
            inside = np.flatnonzero(_inside_open(go, scene.gaps_bl[gid - 1]))
            t_g = int(inside[0])
            if row == 1:
                direction = _direction(hand[0], hand[t_g], "row-1 gap")
            else:
                if rounded is None:
                    rounded = matlab_round2(go)
                s0 = int(np.argmin(np.abs(rounded[:, 1] - scene.row_y[0])))
                direction = _direction(rounded[s0], rounded[t_g], "row-2 gap")
            keypoints.append(
                Keypoint(
                    "gap", row, f"gap {gid}", t_g, config[t_g], direction, (hand[t_g] - prev) / L
                )
            )
            prev = hand[t_g]
            gap_time = t_g
            last_end = None
        else:
            if row not in obj_times:
                raise Rejected("flagged_not_moved", f"row {row}'s object has no motion period")
            t_a, t_b = obj_times[row]
            if t_a > goal or t_b > goal:
                raise Rejected("period_after_goal", f"row {row}'s object moves after the goal")
            start = 0 if row == 1 else (gap_time if last_end is None else last_end)
            if start > t_a:
                start = t_a - BACKOFF
            name = scene.names[obj_index[row]]
            keypoints.append(
                Keypoint(
                    "approach",
                    row,
                    name,
                    t_a,
                    config[t_a],
                    _direction(hand[start], hand[t_a], f"row-{row} approach"),
                    (hand[t_a] - prev) / L,
                )
            )
            keypoints.append(
                Keypoint(
                    "end_of_move",
                    row,
                    name,
                    t_b,
                    config[t_b],
                    _direction(hand[t_a], hand[t_b], f"row-{row} move"),
                    (hand[t_b] - hand[t_a]) / L,
                )
            )
            prev = hand[t_b]
            last_end = t_b
    return keypoints, gap_time, last_end, prev


def _selected_gaps(gap_flags: np.ndarray, flags: tuple[int, int]) -> list[int]:
    """Gap ids used per row (§5.8): flagged go-gaps, with the code's fix-ups (Q38)."""
    sel = [int(i) + 1 for i in np.flatnonzero(gap_flags)]
    if len(sel) == 1 and sel[0] > 4:
        sel = [0, sel[0]]
    if len(sel) > 2 and sum(flags) < 2:
        row1 = [s for s in sel if s <= 4]
        row2 = [s for s in sel if s > 4]
        sel = [min(row1) if row1 else 0, min(row2) if row2 else 0]
    return sel + [0] * (2 - len(sel))


def _moved_by_arm(log: tuple[Event, ...]) -> tuple[str | None, str | None]:
    """Per row, the first obstacle picked or pushed by the arm itself (dominant_object)."""
    out: list[str | None] = [None, None]
    for e in log:
        if e.kind in MOVE_TYPES and e.obj != TARGET and e.dominant in ARM_PARTS:
            row = named_row(e.obj) - 1
            if out[row] is None:
                out[row] = e.obj
    return out[0], out[1]


def _moved_by_geometry(inp: TrialInput, goal: int) -> tuple[str | None, str | None]:
    """Per row, the obstacle displaced most (planar, first sample to goal), if > 1 mm."""
    out: list[str | None] = [None, None]
    best = [POS_CHANGE_TOL, POS_CHANGE_TOL]
    for name in inp.scene.names:
        track = inp.objects.get(name)
        if track is None:
            continue
        end = min(goal, len(track) - 1)
        d = float(np.hypot(*(track[end] - track[0])))
        row = named_row(name) - 1
        if d > best[row]:
            best[row], out[row] = d, name
    return out[0], out[1]
