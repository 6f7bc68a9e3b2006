"""From the ingest tables to the core's inputs, one participant at a time: `TrialInput`s
of the paper's two-row model (the structured block), or `LayoutInput`s of the generalised
model (any block, any layout).

Planar coordinates are Unity (x, z). In a mode that mirrors left-handed participants (Q23),
every x is negated here, before the core sees the trial.
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from pipeline import ingested
from pipeline.core import layout as lay
from pipeline.core import taskspace as ts
from pipeline.core.layout_segmentation import LayoutInput
from pipeline.core.segmentation import Event, Rejected, TrialInput, named_row
from pipeline.dataset import BODIES

FIRST_ROW_Z = -0.105  # the reference's layout check (§1.4)
# The frames' columns the inputs are built from: the time base and every body's planar track.
PLANAR_COLUMNS = [
    "time",
    *(f"{key}_pos_{axis}" for key in dict.fromkeys(BODIES.values()) for axis in "xz"),
]


@dataclasses.dataclass(frozen=True)
class Demo:
    """A structured successful trial to segment, with what the tables say about it."""

    participant: str
    trial: int
    handedness: str | None
    inp: TrialInput | None  # None when the input itself is unusable
    rejected: Rejected | None
    final_positions: dict[str, np.ndarray]  # object -> last planar position of its track


def demo_trials(ingest_dir: Path, blocks: tuple[str, ...] = ("structured",)) -> pa.Table:
    """Successful, ok trials of `blocks` (the paper's: the structured block, §1.1)."""
    trials = ingested.trials(ingest_dir)
    keep = pc.and_(
        pc.and_(
            pc.is_in(trials["block"], pa.array(list(blocks))),
            pc.equal(trials["outcome"], "Success"),
        ),
        pc.equal(trials["status"], "ok"),
    )
    return trials.filter(keep)


@dataclasses.dataclass(frozen=True)
class ParticipantTables:
    """One participant's ingest tables, read once for every model built from them.

    Attributes:
        frames: the frames of the trials read, sorted by (trial, frame).
        bounds: trial -> its rows [start, end) in `frames`.
        objects, logs: trial -> its layout rows and interaction-log rows.
    """

    frames: pa.Table
    bounds: dict[int, tuple[int, int]]
    objects: dict[int, list[dict]]
    logs: dict[int, list[dict]]


def participant_tables(ingest_dir: Path, participant: str, trials: list[int]) -> ParticipantTables:
    """Read `participant`'s frames of `trials`, layouts and interaction logs."""
    ingest_dir = Path(ingest_dir)
    frames = ingested.frames(ingest_dir, participant, sorted(set(trials)), PLANAR_COLUMNS)
    bounds = {t: (int(a), int(b)) for t, a, b in _runs(frames.column("trial").to_numpy())}
    return ParticipantTables(
        frames,
        bounds,
        _grouped(ingested.objects(ingest_dir, participant)),
        _grouped(ingested.interactions(ingest_dir, participant)),
    )


def _inputs(
    ingest_dir: Path,
    participant: str,
    trials: list[dict],
    mirror_left: bool,
    build,
    tables: ParticipantTables | None,
):
    """Per trial row: (row, input, final positions, None) built by `build` from its frames,
    objects and interactions, or (row, None, {}, Rejected)."""
    if tables is None:
        tables = participant_tables(ingest_dir, participant, [r["trial"] for r in trials])
    for row in trials:
        t = row["trial"]
        a, b = tables.bounds[t]
        mirror = mirror_left and row["handedness"] == "left"
        frames = tables.frames.slice(a, b - a)
        try:
            inp, final = build(frames, tables.objects.get(t, []), tables.logs.get(t, []), mirror)
            yield row, inp, final, None
        except Rejected as exc:
            yield row, None, {}, exc


def participant_demos(
    ingest_dir: Path,
    participant: str,
    trials: list[dict],
    mirror_left: bool,
    tables: ParticipantTables | None = None,
) -> list[Demo]:
    """The demos of one participant, inputs built from frames, objects and interactions
    (`tables`, read here when not given: they must hold every trial of `trials`)."""
    return [
        Demo(participant, row["trial"], row["handedness"], inp, exc, final)
        for row, inp, final, exc in _inputs(
            ingest_dir, participant, trials, mirror_left, _trial_input, tables
        )
    ]


@dataclasses.dataclass(frozen=True)
class LayoutDemo:
    """A successful trial of any block, for the generalised model."""

    participant: str
    trial: int
    block: str
    handedness: str | None
    inp: LayoutInput | None
    rejected: Rejected | None
    final_positions: dict[str, np.ndarray]


def participant_layout_demos(
    ingest_dir: Path,
    participant: str,
    trials: list[dict],
    mirror_left: bool,
    tables: ParticipantTables | None = None,
) -> list[LayoutDemo]:
    """The demos of one participant in the generalised model (no layout check: any layout;
    `tables` as in `participant_demos`)."""
    return [
        LayoutDemo(participant, row["trial"], row["block"], row["handedness"], inp, exc, final)
        for row, inp, final, exc in _inputs(
            ingest_dir, participant, trials, mirror_left, _layout_input, tables
        )
    ]


def layout_of(layout_rows: list[dict], mirror: bool = False) -> lay.Layout:
    """The generalised scene of a trial's layout rows (grid and scene layouts)."""
    sign = -1.0 if mirror else 1.0
    grid = sorted((r for r in layout_rows if r["layout"] == "grid"), key=lambda r: r["row_index"])
    target = [r for r in grid if r["kind"] == "target"]
    obstacles = [r for r in grid if r["kind"] == "obstacle"]
    start = [r for r in layout_rows if r["layout"] == "scene" and r["object"] == "StartPoint"]
    table = [r for r in layout_rows if r["layout"] == "scene" and r["object"] == "TableTop"]
    if len(target) != 1 or not start:
        raise Rejected("bad_scene", "the layout has no single Target or no StartPoint")
    table_c = (
        np.array([sign * table[0]["x"], table[0]["z"], table[0]["width"], table[0]["depth"]])
        if table
        else ts.TABLE_C
    )
    return lay.layout(
        [[sign * r["x"], r["z"], r["width"], r["depth"]] for r in obstacles],
        [r["object"] for r in obstacles],
        (sign * target[0]["x"], target[0]["z"]),
        (sign * start[0]["x"], start[0]["z"]),
        table_c,
    )


def _layout_input(frames: pa.Table, layout_rows: list[dict], log: list[dict], mirror: bool):
    scene = layout_of(layout_rows, mirror)
    tracks = {n: xz for n, xz in _object_tracks(frames, scene.names, mirror).items() if len(xz)}
    inp = LayoutInput(**_arm_tracks(frames, mirror), scene=scene, objects=tracks, log=_events(log))
    return inp, {name: xz[-1] for name, xz in tracks.items()}


def _events(log: list[dict]) -> tuple[Event, ...]:
    return tuple(
        Event(
            e["start_time"],
            e["end_time"],
            e["dominant_object"],
            e["non_dominant_object"],
            e["interaction_type"],
        )
        for e in sorted(log, key=lambda e: e["event"])
    )


def _runs(values: np.ndarray):
    if len(values) == 0:
        return
    edges = np.flatnonzero(np.diff(values)) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [len(values)]])
    for s, e in zip(starts, ends, strict=True):
        yield int(values[s]), s, e


def _grouped(table: pa.Table) -> dict[int, list[dict]]:
    groups: dict[int, list[dict]] = defaultdict(list)
    for r in table.to_pylist():
        groups[r["trial"]].append(r)
    return groups


def _xz(frames: pa.Table, key: str, mirror: bool) -> np.ndarray:
    """Planar (x, z) track of a body [m]; NaN where absent; x negated when mirroring."""
    x = frames.column(f"{key}_pos_x").to_numpy(zero_copy_only=False).astype(np.float64)
    z = frames.column(f"{key}_pos_z").to_numpy(zero_copy_only=False).astype(np.float64)
    return np.column_stack([0.0 - x if mirror else x, z])


def _trial_input(frames: pa.Table, layout: list[dict], log: list[dict], mirror: bool):
    def mx(v: float) -> float:
        return 0.0 - v if mirror else v

    grid = sorted((r for r in layout if r["layout"] == "grid"), key=lambda r: r["row_index"])
    target = [r for r in grid if r["kind"] == "target"]
    obstacles = [r for r in grid if r["kind"] == "obstacle"]
    start = [r for r in layout if r["layout"] == "scene" and r["object"] == "StartPoint"]
    if len(target) != 1 or not start:
        raise Rejected("bad_scene", "the layout has no single Target or no StartPoint")
    for r in obstacles:
        if named_row(r["object"]) == 1 and r["z"] != FIRST_ROW_Z:
            raise Rejected("layout_check", f"first-row {r['object']} at z={r['z']}, not -0.105")
    try:
        scene = ts.make_scene(
            [[mx(r["x"]), r["z"], r["width"], r["depth"]] for r in obstacles],
            [r["object"] for r in obstacles],
            (mx(target[0]["x"]), target[0]["z"]),
            (mx(start[0]["x"]), start[0]["z"]),
        )
    except ts.SceneError as exc:
        raise Rejected("bad_scene", str(exc)) from None
    tracks = _object_tracks(frames, scene.names, mirror)
    inp = TrialInput(**_arm_tracks(frames, mirror), scene=scene, objects=tracks, log=_events(log))
    return inp, {name: xz[-1] for name, xz in tracks.items()}


def _object_tracks(frames: pa.Table, names, mirror: bool) -> dict[str, np.ndarray]:
    """Each obstacle's and the Target's planar track, samples without a pose dropped (an
    object file may be one row short)."""
    tracks = {}
    for name in (*names, "Target"):
        xz = _xz(frames, BODIES[name], mirror)
        tracks[name] = xz[~np.isnan(xz).any(axis=1)]
    return tracks


def _arm_tracks(frames: pa.Table, mirror: bool) -> dict[str, np.ndarray]:
    """The hand, elbow and shoulder planar tracks and the time base of a trial's frames."""
    return {
        "hand": _xz(frames, "hand", mirror),
        "elbow": _xz(frames, "elbow", mirror),
        "shoulder": _xz(frames, "shoulder", mirror),
        "time": frames.column("time").to_numpy(),
    }
