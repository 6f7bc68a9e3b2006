"""The segment stage: every demonstration into keypoints and learner examples, per mode.

Outputs under `out`, for each mode in params (`reference`, `corrected`, `general`):
    <mode>/demos.parquet          one row per structured successful trial (general: every
                                  successful trial of every block, with its found rows)
    <mode>/keypoints.parquet      one row per keypoint of each segmented demo
    <mode>/examples_{gap,object,direction,path,arm}.parquet
    report.json                   counts per mode (DVC metric)
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections import Counter
from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pipeline import parallel, schemas
from pipeline.atomic import atomic_dir, claims
from pipeline.core import exact
from pipeline.core.modes import quirks
from pipeline.dataset import BLOCK_NAMES
from pipeline.demos import (
    demo_trials,
    participant_demos,
    participant_layout_demos,
    participant_tables,
)
from pipeline.paramfile import overrides, read
from pipeline.params import SegmentParams
from pipeline.provenance import stamped
from pipeline.segment.tables import add_demo, add_layout_demo, new_tables


def segment_participant(
    ingest_dir: str, participant: str, trials: list[dict], modes: tuple[str, ...]
) -> dict[str, dict[str, pa.Table]]:
    """Segment one participant's demos in every mode; tables per mode. The paper's modes
    take the structured block; the general mode every block."""
    out = {}
    plain = None
    ingest_dir = Path(ingest_dir)
    paper_trials = [r for r in trials if r["block"] == "structured"]
    # one read of every trial given (`run` gives the blocks its modes take) for every mode
    inputs = participant_tables(ingest_dir, participant, [r["trial"] for r in trials])
    for mode in modes:
        q = quirks(mode)
        if q.general_layout:
            tables = new_tables(mode)
            for demo in participant_layout_demos(ingest_dir, participant, trials, True, inputs):
                add_layout_demo(tables, demo)
            out[mode] = {name: cols.table() for name, cols in tables.items()}
            continue
        trials_ = paper_trials
        if q.mirror_left_handed and trials_ and trials_[0]["handedness"] == "left":
            demos = participant_demos(ingest_dir, participant, trials_, True, inputs)
        else:
            plain = plain or participant_demos(ingest_dir, participant, trials_, False, inputs)
            demos = plain
        tables = new_tables()
        for demo in demos:
            add_demo(tables, demo, q)
        out[mode] = {name: cols.table() for name, cols in tables.items()}
    return out


@claims("segment", out="out_dir", inputs=("ingest_dir",))
def run(
    params: SegmentParams,
    ingest_dir: str | os.PathLike,
    out_dir: str | os.PathLike,
    quiet: bool = False,
) -> dict:
    """Segment every demo of the ingest output in `ingest_dir`; return the report."""
    ingest_dir = Path(ingest_dir)
    general = any(quirks(m).general_layout for m in params.modes)
    blocks = BLOCK_NAMES if general else ("structured",)
    demos = demo_trials(ingest_dir, blocks).to_pylist()
    by_participant: dict[str, list[dict]] = {}
    for row in demos:
        by_participant.setdefault(row["participant"], []).append(row)
    jobs = sorted(by_participant.items(), key=lambda kv: -len(kv[1]))
    done = parallel.run_tasks(
        segment_participant,
        [(str(ingest_dir), p, rows, params.modes) for p, rows in jobs],
        workers=params.workers,
        desc="segment",
        unit="participant",
        quiet=quiet,
    )
    results: dict[str, dict] = {job[1]: result for job, result in done}
    structured = sum(r["block"] == "structured" for r in demos)
    report = {"demos": structured, "demos_every_block": len(demos), "modes": {}}
    with atomic_dir(out_dir, "segment") as tmp:
        for mode in params.modes:
            (tmp / mode).mkdir()
            tables = {}
            for name, schema in schemas.segment_tables(mode).items():
                parts = [results[p][mode][name] for p in sorted(results)]
                table = pa.concat_tables(parts) if parts else schema.empty_table()
                tables[name] = _snapped(schemas.conform(table, schema, name))
                pq.write_table(tables[name], tmp / mode / f"{name}.parquet")
            general_mode = quirks(mode).general_layout
            report["modes"][mode] = (layout_report if general_mode else mode_report)(tables)
        (tmp / "report.json").write_text(json.dumps(stamped(report), indent=2) + "\n")
        headline = {
            m: {"segmented": r["segmented"], "rejected": r["rejected"]}
            for m, r in report["modes"].items()
        }
        (tmp / "metrics.json").write_text(json.dumps(headline, indent=1) + "\n")
    return report


def _counts(table: pa.Table, column: str) -> dict:
    return dict(
        sorted(
            Counter(table.column(column).to_pylist()).items(), key=lambda kv: (-kv[1], str(kv[0]))
        )
    )


def layout_report(t: dict[str, pa.Table]) -> dict:
    """Counts of the general mode: per block, segmented and rejected demos, rows found,
    moved obstacles; example counts."""
    demos = t["demos"].to_pandas()
    seg = demos[demos["status"] == "segmented"]
    per_block = {}
    for block, g in demos.groupby("block"):
        s = g[g["status"] == "segmented"]
        per_block[block] = {
            "demos": len(g),
            "segmented": len(s),
            "rejected_by_reason": g.loc[g["status"] == "rejected", "reason_code"]
            .value_counts()
            .to_dict(),
            "rows": {int(k): int(v) for k, v in s["rows"].value_counts().sort_index().items()},
            "moved_objects": {
                int(k): int(v)
                for k, v in s["moved_objects"].map(len).value_counts().sort_index().items()
            },
        }
    return {
        "segmented": len(seg),
        "rejected": int((demos["status"] == "rejected").sum()),
        "per_block": per_block,
        "examples": {
            name: {"rows": t[name].num_rows}
            for name in (
                "examples_gap",
                "examples_object",
                "examples_direction",
                "examples_path",
                "examples_arm",
            )
        },
    }


def mode_report(t: dict[str, pa.Table]) -> dict:
    """Counts of one mode, comparable with docs/algorithm.md §12."""
    demos = t["demos"]
    seg = demos.filter(pc.equal(demos["status"], "segmented"))
    rejected = demos.filter(pc.equal(demos["status"], "rejected"))
    direction = t["examples_direction"]
    rows = seg.to_pylist()
    flags_in_object_rows = {"row1": Counter(), "row2": Counter()}
    for r in rows:
        for k in (1, 2):
            if r[f"row{k}_kind"] == "object":
                flags = r["gap_flags_go"][4 * (k - 1) : 4 * k]
                flags_in_object_rows[f"row{k}"][sum(flags)] += 1
    disagree = Counter()
    for r in rows:
        for k in (1, 2):
            log, armed, geo = (
                r[f"row{k}_object"],
                r[f"row{k}_object_arm"],
                r[f"row{k}_object_geometry"],
            )
            if r[f"row{k}_kind"] != "object":
                continue
            disagree["object_rows"] += 1
            disagree["log_vs_arm_contact"] += log != armed
            disagree["log_vs_geometry"] += log != geo
            disagree["arm_contact_vs_geometry"] += armed != geo
    examples = {}
    for name in ("examples_gap", "examples_object", "examples_path"):
        examples[name] = {
            "rows": t[name].num_rows,
            "positive": int(pc.sum(t[name]["label"]).as_py() or 0),
        }
    examples["examples_direction"] = {
        "rows": direction.num_rows,
        "labels": _counts(direction, "label"),
        "no_block_overlapped": int(pc.sum(pc.invert(direction["overlaps_block"])).as_py() or 0),
    }
    examples["examples_arm"] = {
        "rows": t["examples_arm"].num_rows,
        "dir": _counts(t["examples_arm"], "dir"),
    }
    return {
        "segmented": seg.num_rows,
        "rejected": rejected.num_rows,
        "rejected_by_reason": _counts(rejected, "reason_code"),
        "interaction": _counts(seg, "interaction"),
        "segmented_per_participant": dict(
            sorted(Counter(seg.column("participant").to_pylist()).items())
        ),
        "examples": examples,
        "gap_flags_in_object_rows": {
            k: dict(sorted(v.items())) for k, v in flags_in_object_rows.items()
        },
        "dominant_object_disagreement": dict(disagree),
    }


def _snapped(table: pa.Table) -> pa.Table:
    """Every float value (in lists too) on exact.RESOLUTION's grid, nulls kept: the same
    bytes on any CPU."""
    columns = []
    for field, column in zip(table.schema, table.columns, strict=True):
        kind = field.type
        if pa.types.is_floating(kind) or (
            pa.types.is_list(kind) and pa.types.is_floating(kind.value_type)
        ):
            column = _snap_array(column.combine_chunks())
        columns.append(column)
    return pa.Table.from_arrays(columns, schema=table.schema)


def _snap_array(array: pa.Array) -> pa.Array:
    if pa.types.is_list(array.type):
        values = _snap_array(array.values)
        return pa.ListArray.from_arrays(array.offsets, values, mask=array.is_null())
    values = exact.snap(array.to_numpy(zero_copy_only=False))
    return pa.array(values, type=array.type, mask=array.is_null().to_numpy(zero_copy_only=False))


def main(args) -> int:
    """`hlp` segment: its options are declared in `pipeline/stages.py`."""
    params = read(SegmentParams, args.params, overrides(args, "workers"))
    t0 = time.perf_counter()
    report = run(params, args.inp, args.out, quiet=args.quiet)
    if args.rrd:
        from pipeline.segment.view import save_segment_recording

        save_segment_recording(args.inp, params.rerun_demos, params.rerun_mode, args.rrd)
    for mode, r in report["modes"].items():
        demos = r["segmented"] + r["rejected"]
        print(
            f"segment [{mode}]: {demos} demos, {r['segmented']} segmented, "
            f"{r['rejected']} rejected {json.dumps(r.get('rejected_by_reason', {}))}",
            file=sys.stderr,
        )
    print(f"segment: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
