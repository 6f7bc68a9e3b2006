"""Pyarrow schemas of every table the pipeline writes, declared once, with units.

Each field carries metadata `unit` (and `doc` where the name is not enough). `validate`
checks a table against its schema at a stage boundary and lists every problem at once.
"""

from __future__ import annotations

import pyarrow as pa

from pipeline.dataset import BODY_KEYS, POSE_FIELDS, TRACKER_KEYS
from pipeline.errors import SchemaError


def _f(name: str, type_: pa.DataType, unit: str = "", doc: str = "", nullable: bool = True):
    meta = {}
    if unit:
        meta["unit"] = unit
    if doc:
        meta["doc"] = doc
    return pa.field(name, type_, nullable=nullable, metadata=meta or None)


def _key_fields() -> list[pa.Field]:
    return [
        _f("participant", pa.string(), doc="participant id, e.g. sub_01", nullable=False),
        _f("trial", pa.int16(), doc="trial number (TNNN folder, trial_num)", nullable=False),
    ]


TRIALS = pa.schema(
    [
        *_key_fields(),
        _f("block", pa.string(), doc="practice | structured | unstructured"),
        _f("trial_type", pa.string(), doc="'type' in trial_results.csv: practice | main"),
        _f("block_num", pa.int8()),
        _f("trial_num_in_block", pa.int16()),
        _f("shared_trial", pa.bool_(), doc="same scene for every participant (structured)"),
        _f("trial_name", pa.string(), doc="name of a hand-designed shared scene"),
        _f("outcome", pa.string(), doc="as in trial_results.csv (Success, ArmInteraction, ...)"),
        _f("handedness", pa.string(), doc="left | right (participant_list.csv)"),
        _f("age", pa.float64(), unit="year"),
        _f("gender", pa.string()),
        _f("results_start_time", pa.float64(), unit="s", doc="trial start, VR session time"),
        _f("results_end_time", pa.float64(), unit="s"),
        _f("start_moved_time", pa.float64(), unit="s"),
        _f("target_reached_time", pa.float64(), unit="s"),
        _f("start_pos_x", pa.float64(), unit="m", doc="start x from trial_results.csv"),
        _f("start_x", pa.float64(), unit="m", doc="StartPoint x (scene layout)"),
        _f("start_z", pa.float64(), unit="m", doc="StartPoint z (scene layout)"),
        _f("target_x", pa.float64(), unit="m", doc="Target x (grid layout)"),
        _f("target_z", pa.float64(), unit="m", doc="Target z (grid layout)"),
        _f("n_obstacles", pa.int8()),
        _f("n_samples", pa.int32(), doc="samples on the trial's time base (tracker rows)"),
        _f("t_first", pa.float64(), unit="s", doc="VR time of the first sample"),
        _f("duration", pa.float64(), unit="s", doc="last minus first sample time"),
        _f("n_repeated", pa.int32(), doc="tracker samples whose pose repeats the previous one"),
        _f("n_short_object_files", pa.int8(), doc="object files one row shorter than trackers"),
        _f("n_interactions", pa.int32(), doc="rows of the interaction log"),
        _f("status", pa.string(), doc="ok | quarantined", nullable=False),
        _f("reason_code", pa.string(), doc="quarantine class; null when ok"),
        _f("reason", pa.string(), doc="quarantine reason naming file and fault; null when ok"),
    ]
)


def _frames_schema() -> pa.Schema:
    fields = [
        *_key_fields(),
        _f("frame", pa.int32(), doc="0-based sample index in the trial", nullable=False),
        _f("time", pa.float64(), unit="s", doc="raw VR session time", nullable=False),
    ]
    for body in BODY_KEYS:
        for pf in POSE_FIELDS:
            unit = "m" if pf.startswith("pos") else "deg"
            doc = "Unity frame" if unit == "m" else "Unity Euler angle"
            fields.append(_f(f"{body}_{pf}", pa.float64(), unit=unit, doc=doc))
    for body in TRACKER_KEYS:
        fields.append(
            _f(f"{body}_repeated", pa.bool_(), doc="pose identical to the previous sample")
        )
    return pa.schema(fields)


FRAMES = _frames_schema()

OBJECTS = pa.schema(
    [
        *_key_fields(),
        _f("layout", pa.string(), doc="grid (target, obstacles) | scene (table, start, walls)"),
        _f("row_index", pa.int8(), doc="0-based row in the layout file"),
        _f("object", pa.string(), doc="name as in the layout file"),
        _f("kind", pa.string(), doc="target | obstacle | table | start | end | boundary"),
        _f("x", pa.float64(), unit="m"),
        _f("y", pa.float64(), unit="m"),
        _f("z", pa.float64(), unit="m"),
        _f("width", pa.float64(), unit="m", doc="extent along x"),
        _f("height", pa.float64(), unit="m", doc="extent along y"),
        _f("depth", pa.float64(), unit="m", doc="extent along z"),
    ]
)

INTERACTIONS = pa.schema(
    [
        *_key_fields(),
        _f("event", pa.int32(), doc="0-based row in the interaction log"),
        _f("start_time", pa.float64(), unit="s", doc="VR session time"),
        _f("end_time", pa.float64(), unit="s", doc="null when empty (e.g. target still held)"),
        _f("dominant_object", pa.string(), doc="Hand | HandToWrist | WristToElbow | object"),
        _f("non_dominant_object", pa.string(), doc="the object touched"),
        _f("interaction_type", pa.string(), doc="PickedUp | Pushed | LeftGate | RightGate"),
    ]
)


def validate(table: pa.Table, schema: pa.Schema, name: str) -> None:
    """Check `table` against `schema`; raise SchemaError listing every problem.

    Checks: every schema field present with its type, no unexpected columns, no nulls in
    non-nullable fields.
    """
    problems = []
    for field in schema:
        if field.name not in table.column_names:
            problems.append(f"missing column '{field.name}'")
            continue
        col = table.column(field.name)
        if not col.type.equals(field.type):
            problems.append(f"column '{field.name}' is {col.type}, expected {field.type}")
        if not field.nullable and col.null_count:
            problems.append(f"column '{field.name}' has {col.null_count} nulls")
    extra = sorted(set(table.column_names) - set(schema.names))
    if extra:
        problems.append(f"unexpected columns {extra}")
    if problems:
        raise SchemaError(f"{name}: " + "; ".join(problems))


def conform(table: pa.Table, schema: pa.Schema, name: str) -> pa.Table:
    """Validate, then return the table with the schema's column order and field metadata."""
    validate(table, schema, name)
    return table.select(schema.names).cast(schema)
