"""From the ingest tables to the core's `TrialInput`s: one participant at a time.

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
from pipeline.core import taskspace as ts
from pipeline.core.segmentation import Event, Rejected, TrialInput, named_row
from pipeline.dataset import BODIES

FIRST_ROW_Z = -0.105  # the reference's layout check (§1.4)


@dataclasses.dataclass(frozen=True)
class Demo:
    """A structured successful trial to segment, with what the tables say about it."""

    participant: str
    trial: int
    handedness: str | None
    inp: TrialInput | None  # None when the input itself is unusable
    rejected: Rejected | None
    final_positions: dict[str, np.ndarray]  # object -> last planar position of its track


def demo_trials(ingest_dir: Path) -> pa.Table:
    """Structured, successful, ok trials: the demonstrations (§1.1)."""
    trials = ingested.trials(ingest_dir)
    keep = pc.and_(
        pc.and_(pc.equal(trials["block"], "structured"), pc.equal(trials["outcome"], "Success")),
        pc.equal(trials["status"], "ok"),
    )
    return trials.filter(keep)


def participant_demos(
    ingest_dir: Path, participant: str, trials: list[dict], mirror_left: bool
) -> list[Demo]:
    """The demos of one participant, inputs built from frames, objects and interactions."""
    ingest_dir = Path(ingest_dir)
    wanted = {r["trial"] for r in trials}
    frames = ingested.frames(ingest_dir, participant, sorted(wanted))  # sorted, no repeats
    objects = _grouped(ingested.objects(ingest_dir, participant))
    logs = _grouped(ingested.interactions(ingest_dir, participant))
    trial_col = frames.column("trial").to_numpy()
    bounds = {t: (int(a), int(b)) for t, a, b in _runs(trial_col)}
    out = []
    for row in trials:
        t = row["trial"]
        a, b = bounds[t]
        mirror = mirror_left and row["handedness"] == "left"
        try:
            inp, final = _trial_input(
                frames.slice(a, b - a), objects.get(t, []), logs.get(t, []), mirror
            )
            out.append(Demo(participant, t, row["handedness"], inp, None, final))
        except Rejected as exc:
            out.append(Demo(participant, t, row["handedness"], None, exc, {}))
    return out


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
    tracks, final = {}, {}
    for name in (*scene.names, "Target"):
        xz = _xz(frames, BODIES[name], mirror)
        xz = xz[~np.isnan(xz).any(axis=1)]  # an object file may be one row short
        tracks[name] = xz
        final[name] = xz[-1]
    events = tuple(
        Event(
            e["start_time"],
            e["end_time"],
            e["dominant_object"],
            e["non_dominant_object"],
            e["interaction_type"],
        )
        for e in sorted(log, key=lambda e: e["event"])
    )
    inp = TrialInput(
        hand=_xz(frames, "hand", mirror),
        elbow=_xz(frames, "elbow", mirror),
        shoulder=_xz(frames, "shoulder", mirror),
        time=frames.column("time").to_numpy(),
        scene=scene,
        objects=tracks,
        log=events,
    )
    return inp, final
