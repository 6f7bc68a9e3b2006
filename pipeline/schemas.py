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


# ---- segment stage --------------------------------------------------------------------------

_RAD, _M, _NORM = "rad", "m", "1 (divided by the table diagonal or width)"


def _float_fields(spec: list[tuple[str, str, str]]) -> list[pa.Field]:
    return [_f(name, pa.float64(), unit=unit, doc=doc) for name, unit, doc in spec]


DEMOS = pa.schema(
    [
        *_key_fields(),
        _f("status", pa.string(), doc="segmented | rejected", nullable=False),
        _f("reason_code", pa.string(), doc="why rejected; null when segmented"),
        _f("reason", pa.string()),
        _f("handedness", pa.string()),
        _f("mirrored", pa.bool_(), doc="x negated (left-hander, corrected mode)"),
        _f("n_samples", pa.int32()),
        _f("goal", pa.int32(), doc="sample closest to the target (end of the go trajectory)"),
        _f("interaction", pa.string(), doc="per-row flags, e.g. '[1 0]' (1: moved an object)"),
        _f("gap_flags_go", pa.list_(pa.int8()), doc="8 raw go-trajectory gap flags"),
        _f("row1_kind", pa.string(), doc="gap | object"),
        _f("row1_gap", pa.int8(), doc="gap id 1-4 when row 1 went through a gap"),
        _f("row1_object", pa.string(), doc="obstacle moved in row 1"),
        _f("row1_direction", pa.string(), doc="block the row-1 obstacle was moved to (Cd label)"),
        _f("row1_interaction", pa.string(), doc="PickedUp | Pushed: the kept log event"),
        _f("row2_kind", pa.string()),
        _f("row2_gap", pa.int8(), doc="gap id 5-8 when row 2 went through a gap"),
        _f("row2_object", pa.string()),
        _f("row2_direction", pa.string()),
        _f("row2_interaction", pa.string()),
        _f("moved_objects", pa.list_(pa.string()), doc="first picked/pushed per row, log order"),
        _f("path_i", pa.int8(), doc="Cc label cell: row-1 element 1-7 (1-4 gaps, 5-7 objects)"),
        _f("path_j", pa.int8(), doc="Cc label cell: row-2 element 1-7"),
        _f("n_keypoints", pa.int8()),
        _f("l_se", pa.float64(), unit=_M, doc="mean shoulder-elbow length"),
        _f("l_eh", pa.float64(), unit=_M, doc="mean elbow-hand length"),
        _f("row1_object_arm", pa.string(), doc="first obstacle moved by the arm (dominant_object)"),
        _f("row2_object_arm", pa.string()),
        _f("row1_object_geometry", pa.string(), doc="row-1 obstacle displaced most by the goal"),
        _f("row2_object_geometry", pa.string()),
    ]
)

# The generalised model (mode `general`): one row per successful trial of every block.
LAYOUT_DEMOS = pa.schema(
    [
        *_key_fields(),
        _f("block", pa.string(), doc="practice | structured | unstructured", nullable=False),
        _f("status", pa.string(), doc="segmented | rejected", nullable=False),
        _f("reason_code", pa.string(), doc="why rejected; null when segmented"),
        _f("reason", pa.string()),
        _f("handedness", pa.string()),
        _f("mirrored", pa.bool_(), doc="x negated (left-hander)"),
        _f("n_samples", pa.int32()),
        _f("goal", pa.int32(), doc="sample closest to the target"),
        _f("rows", pa.int8(), doc="rows found between the start and the target"),
        _f("row_depths", pa.list_(pa.float64()), unit=_M, doc="each row's depth along the reach"),
        _f("decisions", pa.list_(pa.string()), doc="per row: gap | object"),
        _f("elements", pa.list_(pa.string()), doc="per row: 'gap k' or the obstacle moved"),
        _f("moved_objects", pa.list_(pa.string()), doc="every obstacle moved, by time"),
        _f("through_obstacle", pa.list_(pa.int8()), doc="rows crossed over an unmoved obstacle"),
        _f("n_keypoints", pa.int8()),
        _f("l_se", pa.float64(), unit=_M, doc="mean shoulder-elbow length"),
        _f("l_eh", pa.float64(), unit=_M, doc="mean elbow-hand length"),
    ]
)

KEYPOINTS = pa.schema(
    [
        *_key_fields(),
        _f("k", pa.int8(), doc="keypoint index; 0 is the start"),
        _f("kind", pa.string(), doc="start | gap | approach | end_of_move | target"),
        _f("row", pa.int8(), doc="0 start, 1 or 2 a row, 3 the target"),
        _f("element", pa.string(), doc="'gap 4', an obstacle name, 'Target' or ''"),
        _f("sample", pa.int32(), doc="0-based sample index"),
        _f("time", pa.float64(), unit="s", doc="VR session time"),
        *_float_fields(
            [
                ("hand_x", _M, ""),
                ("hand_z", _M, ""),
                ("theta_sh", _RAD, "shoulder angle"),
                ("theta_el", _RAD, "elbow angle"),
            ]
        ),
        _f("direction", pa.string(), doc="approach direction (dir8); '--' for the start"),
        *_float_fields(
            [("disp_x", "1", "displacement since the previous keypoint / L"), ("disp_z", "1", "")]
        ),
    ]
)

EXAMPLES_GAP = pa.schema(
    [
        *_key_fields(),
        _f("gap", pa.int8(), doc="gap id 1-8"),
        *_float_fields(
            [
                ("d_start", _NORM, "gap centre to start"),
                ("d_target", _NORM, "gap centre to target"),
                ("size", _NORM, "gap diagonal"),
                ("theta_start", _RAD, "atan2 start -> gap"),
                ("theta_target", _RAD, "atan2 target -> gap"),
            ]
        ),
        _f("label", pa.int8(), doc="1: the human went through this gap"),
    ]
)

EXAMPLES_OBJECT = pa.schema(
    [
        *_key_fields(),
        _f("object_index", pa.int8(), doc="1-6, layout file order"),
        _f("object", pa.string()),
        *_float_fields(
            [
                ("d_start", _NORM, ""),
                ("d_target", _NORM, ""),
                ("size", _NORM, ""),
                ("theta_start", _RAD, ""),
                ("theta_target", _RAD, ""),
                ("free_mean", "1", "mean free fraction of the 8 blocks"),
                ("target_overlap", _NORM, "x overlap with the target"),
            ]
        ),
        _f("label", pa.int8(), doc="1: the human moved this obstacle"),
    ]
)

EXAMPLES_DIRECTION = pa.schema(
    [
        *_key_fields(),
        _f("object", pa.string()),
        *_float_fields(
            [
                (f"free_{b}", "1", f"free fraction of block {b}")
                for b in ("FF", "BB", "LL", "RR", "FR", "FL", "BR", "BL")
            ]
        ),
        _f("hand_dir", pa.string(), doc="approach direction of the hand (categorical)"),
        _f("target_dir", pa.string(), doc="dir8 object corner -> target corner (categorical)"),
        _f("label", pa.string(), doc="block the obstacle was moved to"),
        _f("overlaps_block", pa.bool_(), doc="final position overlaps some block"),
    ]
)

EXAMPLES_PATH = pa.schema(
    [
        *_key_fields(),
        _f("i", pa.int8(), doc="row-1 element 1-7 (1-4 gaps, 5-7 obstacles)"),
        _f("j", pa.int8(), doc="row-2 element 1-7"),
        *_float_fields(
            [
                ("dist", _NORM, "|dx|"),
                ("orient", "1", "dx/dz minus start-target"),
                ("collision", "1", "line-sampling overlap"),
                ("overlap", _NORM, "x overlap with the target band"),
            ]
        ),
        _f("label", pa.int8(), doc="1: the human's path"),
    ]
)

EXAMPLES_ARM = pa.schema(
    [
        *_key_fields(),
        _f("k", pa.int8(), doc="transition from keypoint k-1 to k"),
        *_float_fields(
            [
                ("cur_sh", _RAD, ""),
                ("cur_el", _RAD, ""),
                ("dist_x", "1", "displacement / L (reference: / L^2, Q7)"),
                ("dist_z", "1", ""),
            ]
        ),
        _f("dir", pa.string(), doc="approach direction (categorical)"),
        *_float_fields([("next_sh", _RAD, ""), ("next_el", _RAD, "")]),
    ]
)

SEGMENT_TABLES = {
    "demos": DEMOS,
    "keypoints": KEYPOINTS,
    "examples_gap": EXAMPLES_GAP,
    "examples_object": EXAMPLES_OBJECT,
    "examples_direction": EXAMPLES_DIRECTION,
    "examples_path": EXAMPLES_PATH,
    "examples_arm": EXAMPLES_ARM,
}
LAYOUT_TABLES = {**SEGMENT_TABLES, "demos": LAYOUT_DEMOS}


def segment_tables(mode: str) -> dict[str, pa.Schema]:
    """The segment stage's tables of a mode (the general mode's demos differ)."""
    return LAYOUT_TABLES if mode == "general" else SEGMENT_TABLES


# ---- train stage ----------------------------------------------------------------------------

SPLITS = pa.schema(
    [
        _f(
            "fold", pa.int8(), doc="0-based fold (a 'combination' in the reference)", nullable=False
        ),
        _f("participant", pa.string(), nullable=False),
        _f("role", pa.string(), doc="train | test", nullable=False),
    ]
)


# ---- evaluate stage -------------------------------------------------------------------------


def _eval_fields() -> list[pa.Field]:
    ints = (
        "fold",
        "d1",
        "d2",
        "e1",
        "e2",
        "e1_paper",
        "e2_paper",
        "e1_reference",
        "e2_reference",
        "gap_correct",
        "gaps",
        "object_correct",
        "objects",
        "human_element1",
        "human_element2",
        "plan_element1",
        "plan_element2",
        "config_count",
        "candidate_paths",
    )
    strings = (
        "mode",
        "block",
        "interaction",
        "human_row1",
        "human_row2",
        "plan_row1",
        "plan_row2",
    )
    floats = {
        "s_hlp": "1",
        "s_hlp_reference": "1",
        "s_hlp_paper": "1",
        "config_sq_error_sh": "rad^2",
        "config_sq_error_el": "rad^2",
        "collision": "1",
    }
    return [
        *_key_fields(),
        *(_f(n, pa.int16()) for n in ints),
        *(_f(n, pa.string()) for n in strings),
        *(_f(n, pa.float64(), unit=u) for n, u in floats.items()),
        *_general_fields(),
    ]


def _general_fields() -> list[pa.Field]:
    """The generalised model's columns (mode `general`, any number of rows; null for the
    two-row modes except method: `hlp`, the paper's least-collision selection, or
    `hlp_learned`, the learned selector's)."""
    return [
        _f(
            "method",
            pa.string(),
            doc="hlp | hlp_learned (two-row modes, learned selection) | line (straight-line "
            "rule) | random (valid plan) | hlp_oracle (diagnostic)",
        ),
        _f("rows", pa.int16(), doc="rows found"),
        _f("human", pa.string(), doc="per row the person's element, ' > '-joined"),
        _f("plan", pa.string(), doc="per row the plan's element, ' > '-joined"),
        _f("i_d", pa.float64(), unit="1", doc="mean over rows of D_n"),
        _f("i_e", pa.float64(), unit="1", doc="mean over rows of E_n"),
        _f("exact", pa.bool_(), doc="the plan moves exactly the obstacles the person moved"),
        _f("jaccard", pa.float64(), unit="1", doc="|moved by both| / |by either| (1: none)"),
        _f("moved_human", pa.int16(), doc="obstacles the person moved"),
        _f("moved_plan", pa.int16(), doc="obstacles the plan moves"),
        _f("ood_rows", pa.int16(), doc="rows whose every score was far from the data"),
    ]


# One row per evaluated trial, mode, fold and method (hlp evaluate, data/evaluated/
# trials.parquet): the two-row modes on the structured block (Table I), and the general
# mode on every block beside its two baselines (reports/generalisation.md).
EVAL_TRIALS = pa.schema(_eval_fields())
# The planner's time of a trial: measured in memory for reports/timings/, never written into
# the evaluated trials (a rerun must give the same bytes).
PLAN_SECONDS = _f("plan_seconds", pa.float64(), unit="s", doc="the planner's wall time")

# One row per robot scene and method (hlp deploy, data/deployed/results.parquet).
DEPLOY_RUNS = pa.schema(
    [
        _f(
            "condition",
            pa.string(),
            doc="generalisation_1 | generalisation_2_<objects>",
            nullable=False,
        ),
        _f("scene", pa.int32(), doc="the scene's index within its condition", nullable=False),
        _f("scene_name", pa.string(), doc="scene name, e.g. gen1_000", nullable=False),
        _f("method", pa.string(), doc="hlp | sto | corridor | line", nullable=False),
        _f("seed", pa.int32(), doc="the optimiser's seed index (0 for the line)", nullable=False),
        _f(
            "check",
            pa.string(),
            doc="null: a sweep run; immovable_line | free_corridor: a power check",
        ),
        _f("objects", pa.int16(), doc="obstacles in the scene"),
        _f("corridor", pa.bool_(), doc="a corridor for the robot's closed hand exists"),
        _f("corridor_width_m", pa.float64(), unit="m", doc="widest disc from start to target"),
        _f("success", pa.bool_(), doc="the paper's: target in the pre-grasp region, none off"),
        _f("strict_success", pa.bool_(), doc="success, nothing in the hand, toppled or over"),
        _f("clean_success", pa.bool_(), doc="strict, no fixed part touched, no force >= 60 N"),
        _f("steps", pa.int64(), doc="simulation steps over every rollout (the budget's unit)"),
        _f("steps_to_success", pa.int64(), doc="steps when the kept sequence first succeeded"),
        _f("steps_to_strict", pa.int64(), doc="steps when it was first a strict success"),
        _f("steps_to_clean", pa.int64(), doc="steps when it was first a clean success"),
        _f("iterations", pa.int16(), doc="optimiser iterations"),
        _f("rollouts", pa.int32(), doc="rollouts simulated (the initial one included)"),
        _f("stop", pa.string(), doc="clean | iterations | budget | patience | wall_cap | none"),
        _f(
            "init_cpu_s",
            pa.float64(),
            unit="s",
            doc="CPU time of the plan and conversion, or the line",
        ),
        _f("opt_cpu_s", pa.float64(), unit="s", doc="CPU time of the optimisation"),
        _f("cpu_s", pa.float64(), unit="s", doc="init_cpu_s + opt_cpu_s (this process)"),
        _f("setup_cpu_s", pa.float64(), unit="s", doc="CPU time of the scene's model and start IK"),
        _f("segments", pa.int16(), doc="control points of the sequence"),
        _f("duration_s", pa.float64(), unit="s", doc="simulated motion, before settling"),
        _f("start_ik_converged", pa.bool_(), doc="IK reached the start pose"),
        _f("ik_converged", pa.bool_(), doc="IK reached every waypoint"),
        _f("cost_initial", pa.float64(), doc="cost of the initial sequence"),
        _f("cost_final", pa.float64(), doc="cost of the kept sequence"),
        _f("error_horizontal_m", pa.float64(), unit="m", doc="pinch site to target axis"),
        _f("error_vertical_m", pa.float64(), unit="m", doc="pinch site to target centre"),
        _f("dropped", pa.int16(), doc="objects off the table at the end"),
        _f("boundary", pa.int16(), doc="objects hanging over the table's edge at the end"),
        _f("toppled", pa.int16(), doc="obstacles leaning more than 45 degrees at the end"),
        _f("target_toppled", pa.bool_(), doc="the target leaning more than 45 degrees"),
        _f("intruders", pa.int16(), doc="obstacles in the pre-grasp region or the hand"),
        _f("near_hand", pa.int16(), doc="obstacles within 3 cm of the space in the hand"),
        _f("displaced", pa.int16(), doc="obstacles moved more than 1 cm"),
        _f("displacement_max_m", pa.float64(), unit="m", doc="largest obstacle displacement"),
        _f("contact_steps", pa.int32(), doc="5 ms steps with a robot-object contact"),
        _f("obstacles_touched", pa.int16(), doc="obstacles the robot touched"),
        _f("max_force_n", pa.float64(), unit="N", doc="largest robot-object contact force"),
        _f("fixed_steps", pa.int32(), doc="5 ms steps with the robot on the table or floor"),
        _f("plan", pa.string(), doc="the initial sequence's waypoint labels"),
        _f(
            "history_steps",
            pa.list_(pa.int64()),
            doc="steps after the first rollout and each iteration",
        ),
        _f("history_cost", pa.list_(pa.float64()), doc="the kept sequence's cost there"),
        _f(
            "history_flags",
            pa.list_(pa.int8()),
            doc="its verdicts there: 1 success, 2 strict, 4 clean",
        ),
    ]
)
