"""Ingest one participant: read, validate and assemble every trial, write frames and MCAP.

This runs in a worker process (participants are independent). Files of one shape across
all the participant's trials are parsed in one call (`csvfast`); per-trial checks then work
on numpy views. A fault in one trial quarantines that trial only.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import mcap_io, schemas
from pipeline.dataset import (
    BODIES,
    INTERACTION_HEADER,
    LAYOUT_HEADER,
    MOVEMENT_RE,
    OBJECTS,
    POSE_FIELDS,
    TARGET,
    TRACKER_HEADER,
    TRACKERS,
    object_header,
    trial_dir,
)
from pipeline.ingest import foxglove
from pipeline.ingest.assemble import (
    TrialFiles,
    _layout_rows,
    _log_rows,
    _mcap_metadata,
    _PoseArrays,
    _rows,
    _track_columns,
)
from pipeline.ingest.csvfast import CsvFile, parse_many, split_csv
from pipeline.ingest.faults import Fault, TrialFault
from pipeline.ingest.results import Participant, ResultsRow, parse_results
from pipeline.ingest.source import DatasetSource, SourceSpec

POSE_TEXT = pa.schema([(n, pa.string()) for n in ("time", *POSE_FIELDS)])
LAYOUT = pa.schema(
    [("object", pa.string())] + [(n, pa.float64()) for n in LAYOUT_HEADER.split(",")[1:]]
)
LOG = pa.schema(
    [
        ("start_time", pa.float64()),
        ("end_time", pa.float64()),
        ("dominant_object", pa.string()),
        ("non_dominant_object", pa.string()),
        ("interaction_type", pa.string()),
    ]
)


# How frames/<p>.parquet is written: zstd; the keys, counters and flags dictionary-encoded,
# the float tracks plain (a dictionary of ~90,000 distinct values a column costs time and
# bytes: -24% and -22% for a participant's file without it, measured on sub_03).
FRAMES_PARQUET = {
    "compression": "zstd",
    "use_dictionary": [f.name for f in schemas.FRAMES if not pa.types.is_floating(f.type)],
}


@dataclasses.dataclass
class ParticipantResult:
    """What a worker hands back: small tables and counts (frames and MCAP are on disk)."""

    participant: str
    trials: list[dict]
    objects: pa.Table
    interactions: pa.Table
    samples_read: int
    messages_written: int
    transforms_written: int  # FrameTransforms messages: one per pose sample not held
    samples_held: int  # object samples equal to both neighbours, held by the viewer
    ignored_files: list[str]
    problems: list[str]


def ingest_participant(
    spec: SourceSpec,
    participant: str,
    info: Participant | None,
    out_dir: str,
    compression: str,
    level: int,
) -> ParticipantResult:
    """Ingest every trial of `participant`; write frames/<p>.parquet and mcap/<p>/TNNN.mcap."""
    return _ingest(_open(spec), participant, info, Path(out_dir), compression, level)


_OPEN_SOURCES: dict[SourceSpec, DatasetSource] = {}


def _open(spec: SourceSpec) -> DatasetSource:
    """The source, opened once per process (reading a zip's directory costs ~0.4 s)."""
    if spec not in _OPEN_SOURCES:
        _OPEN_SOURCES[spec] = DatasetSource(spec)
    return _OPEN_SOURCES[spec]


def _trial_members(source: DatasetSource, participant: str) -> dict[int, list[str]]:
    by_trial: dict[int, list[str]] = {}
    prefix = participant + "/"
    for member in source.members:
        if not member.startswith(prefix):
            continue
        parts = member.split("/")
        if len(parts) >= 3 and len(parts[1]) == 4 and parts[1][0] == "T" and parts[1][1:].isdigit():
            by_trial.setdefault(int(parts[1][1:]), []).append(member)
    return by_trial


def _gather(
    source: DatasetSource, participant: str, trial: int, members: list[str], ignored: list[str]
) -> TrialFiles:
    """Split the trial's files and check names and headers; raise TrialFault on a fault."""
    t = trial_dir(trial)
    base = f"{participant}/{t}"
    expected = {
        "grid": f"{base}/scene/grid_objects_layout_{t}.csv",
        "scene": f"{base}/scene/scene_layout_{t}.csv",
        "log": f"{base}/movement/interaction_log_{t}.csv",
    }
    tracks: dict[str, str] = {}
    for member in members:
        name = member.rsplit("/", 1)[-1]
        if member in expected.values():
            continue
        m = MOVEMENT_RE.match(name)
        if member.startswith(f"{base}/movement/") and m and int(m["trial"]) == trial:
            if m["stem"] not in BODIES:
                raise TrialFault(
                    "unknown_object",
                    f"{member}: unknown object '{m['stem']}'; known: {sorted(BODIES)}",
                )
            tracks[m["stem"]] = member
        else:
            ignored.append(member)
    present = set(members)
    for stem in (*TRACKERS, TARGET):
        if stem not in tracks:
            raise TrialFault("missing_file", f"{base}/movement/{stem}_movement_{t}.csv is missing")
    for member in expected.values():
        if member not in present:
            raise TrialFault("missing_file", f"{member} is missing")
    files = {k: split_csv(m, source.read(m)) for k, m in expected.items()}
    _check_header(files["grid"], LAYOUT_HEADER)
    _check_header(files["scene"], LAYOUT_HEADER)
    _check_header(files["log"], INTERACTION_HEADER)
    split = {}
    for stem, member in tracks.items():
        f = split_csv(member, source.read(member))
        _check_header(f, TRACKER_HEADER if stem in TRACKERS else object_header(stem))
        if f.n_rows == 0:
            raise TrialFault("bad_csv", f"{member}: no data rows (truncated?)")
        split[stem] = f
    return TrialFiles(trial, split, files["grid"], files["scene"], files["log"])


def _check_header(f: CsvFile, expected: str) -> None:
    if ",".join(name.strip() for name in f.header.split(",")) != expected:
        raise TrialFault(
            "bad_csv", f"{f.member} line 1: header {f.header!r}, expected {expected!r}"
        )


def _ingest(source, participant, info, out: Path, compression, level) -> ParticipantResult:
    rows, pending, ignored, problems = _discover(source, participant, info)
    batches = _Batches(pending)
    (out / "mcap" / participant).mkdir(parents=True, exist_ok=True)
    (out / "frames").mkdir(parents=True, exist_ok=True)
    frames, objects, interactions = [], [], []
    messages = transforms = held = 0
    for k, tf in enumerate(pending):
        row = rows[tf.trial]
        try:
            trial = _assemble(tf, *batches.parts(k), batches)
        except TrialFault as exc:
            _quarantine(row, exc.fault)
            continue
        row.update(trial.summary)
        keys = {"participant": participant, "trial": tf.trial}
        frames.append((tf.trial, trial.frames))
        objects.extend({**r, **keys} for r in (*trial.grid, *trial.scene))
        interactions.extend({**e, **keys} for e in trial.events)
        tracks, n_held = foxglove.trial_channels(
            batches.documents, trial.movement, trial.grid, trial.scene, trial.events, row
        )
        messages += mcap_io.write_mcap(
            out / "mcap" / participant / f"{trial_dir(tf.trial)}.mcap",
            tracks,
            _mcap_metadata(row, trial.grid, trial.scene, trial.events),
            compression,
            level,
        )
        held += n_held
        transforms += sum(len(t.payloads) for t in tracks if t.schema == mcap_io.FRAME_TRANSFORMS)
    if frames:
        table = schemas.conform(_frames_table(participant, frames), schemas.FRAMES, "frames")
        pq.write_table(table, out / "frames" / f"{participant}.parquet", **FRAMES_PARQUET)
    return ParticipantResult(
        participant=participant,
        trials=list(rows.values()),
        objects=_table(objects, schemas.OBJECTS, "objects"),
        interactions=_table(interactions, schemas.INTERACTIONS, "interactions"),
        samples_read=int(batches.movement.table.num_rows),
        messages_written=messages,
        transforms_written=transforms,
        samples_held=held,
        ignored_files=ignored,
        problems=problems,
    )


def _frames_table(participant: str, trials: list[tuple[int, dict[str, np.ndarray]]]) -> pa.Table:
    """The participant's frames: each ok trial's columns (`_track_columns`), in trial order,
    made into Arrow arrays once."""
    counts = [len(columns["frame"]) for _, columns in trials]
    arrays = {
        name: pa.array(v, from_pandas=v.dtype == np.float64 and name != "time")  # NaN: null
        for name in trials[0][1]
        for v in [np.concatenate([columns[name] for _, columns in trials])]
    }
    arrays["participant"] = pa.array([participant] * sum(counts), pa.string())
    arrays["trial"] = pa.array(np.repeat([t for t, _ in trials], counts).astype(np.int16))
    return pa.table(arrays)


def _table(rows: list[dict], schema: pa.Schema, name: str) -> pa.Table:
    return schemas.conform(pa.Table.from_pylist(rows, schema), schema, name)


def _discover(source, participant, info):
    """Trial rows (every trial found, with trial-level faults), and the files of the rest."""
    by_trial = _trial_members(source, participant)
    results_member = f"{participant}/trial_results.csv"
    problems: list[str] = []
    if results_member in source.members:
        results, problems = parse_results(source.read(results_member), results_member)
    else:
        results = {}
        problems.append(f"{results_member} is missing")
    ignored = [
        m
        for m in source.members
        if m.startswith(participant + "/") and m.count("/") == 1 and m != results_member
    ]
    rows: dict[int, dict] = {}
    pending: list[TrialFiles] = []
    for trial in sorted(set(by_trial) | set(results)):
        rows[trial] = row = _base_row(participant, trial, results.get(trial), info)
        fault = _trial_level_fault(participant, trial, results, by_trial, info, results_member)
        if fault is None:
            try:
                pending.append(_gather(source, participant, trial, by_trial[trial], ignored))
            except TrialFault as exc:
                fault = exc.fault
        if fault is not None:
            _quarantine(row, fault)
    return rows, pending, ignored, problems


class _Batches:
    """The participant's files parsed in three batches: movement, layouts, interaction logs."""

    def __init__(self, pending: list[TrialFiles]):
        self.movement = parse_many(
            [f for tf in pending for f in tf.tracks.values()], POSE_TEXT, POSE_TEXT.names
        )
        self.layouts = parse_many([f for tf in pending for f in (tf.grid, tf.scene)], LAYOUT)
        self.logs = parse_many([tf.log for tf in pending], LOG, nullable=frozenset({"end_time"}))
        self.layout_rows = self.layouts.table.to_pylist()
        self.log_rows = self.logs.table.to_pylist()
        self.pose = _PoseArrays(self.movement)
        self.documents = foxglove.MovementDocuments(
            self.pose.text,
            self.pose.time,
            self.pose.pose,
            [None if isinstance(p, Fault) else p for p in self.movement.parts],
            [BODIES[stem] for tf in pending for stem in tf.tracks],
        )
        self._pending = pending
        self._first_track = np.concatenate([[0], np.cumsum([len(tf.tracks) for tf in pending])])

    def parts(self, k: int):
        """(movement parts by stem, grid part, scene part, log part) of pending trial k."""
        tf = self._pending[k]
        a, b = self._first_track[k], self._first_track[k + 1]
        movement = dict(zip(tf.tracks, self.movement.parts[a:b], strict=True))
        return (
            movement,
            self.layouts.parts[2 * k],
            self.layouts.parts[2 * k + 1],
            self.logs.parts[k],
        )


@dataclasses.dataclass
class AssembledTrial:
    """One ok trial: frames (wide columns), tracked bodies, layout rows, log rows, trial-row
    fields."""

    frames: dict[str, np.ndarray]
    movement: dict[str, tuple[int, int]]  # body key -> (start, rows) in the parsed batch
    grid: list[dict]
    scene: list[dict]
    events: list[dict]
    summary: dict


def _assemble(tf: TrialFiles, movement, grid_part, scene_part, log_part, batches: _Batches):
    """Check and assemble one trial; raise TrialFault on the first fault found."""
    for part in (*movement.values(), grid_part, scene_part, log_part):
        if isinstance(part, Fault):
            raise TrialFault(part.code, part.message)
    frames = _track_columns(tf, movement, batches.pose)
    grid, scene = _layout_rows(
        tf, _rows(batches.layout_rows, grid_part), _rows(batches.layout_rows, scene_part)
    )
    events = _log_rows(tf, _rows(batches.log_rows, log_part))
    time = frames["time"]
    n = len(time)
    target = next(r for r in grid if r["kind"] == "target")
    start = next((r for r in scene if r["object"] == "StartPoint"), None)
    summary = dict(
        n_samples=n,
        t_first=float(time[0]),
        duration=float(time[-1] - time[0]),
        n_repeated=sum(int(frames[f"{b}_repeated"].sum()) for b in TRACKERS.values()),
        n_short_object_files=sum(1 for s, p in movement.items() if s in OBJECTS and p[1] < n),
        n_interactions=len(events),
        n_obstacles=sum(1 for r in grid if r["kind"] == "obstacle"),
        target_x=target["x"],
        target_z=target["z"],
        start_x=start["x"] if start else None,
        start_z=start["z"] if start else None,
    )
    parts = {key: movement[stem] for stem, key in BODIES.items() if stem in movement}
    return AssembledTrial(frames, parts, grid, scene, events, summary)


def _base_row(participant: str, trial: int, res: ResultsRow | None, info: Participant | None):
    row = {name: None for name in schemas.TRIALS.names}
    row.update(participant=participant, trial=trial, status="ok")
    if res is not None:
        row.update(res.values)
    if info is not None:
        row.update(handedness=info.handedness, age=info.age, gender=info.gender)
    return row


def _trial_level_fault(participant, trial, results, by_trial, info, results_member):
    base = f"{participant}/{trial_dir(trial)}"
    if info is None:
        return Fault("unknown_participant", f"{participant} is not in participant_list.csv")
    if trial not in results:
        return Fault("not_in_results", f"{base}: folder present but no row in {results_member}")
    if trial not in by_trial:
        return Fault(
            "no_folder",
            f"{results_member} line {results[trial].line}: trial {trial} has no folder {base}",
        )
    return results[trial].fault


def _quarantine(row: dict, fault: Fault) -> None:
    row.update(status="quarantined", reason_code=fault.code, reason=fault.message)
