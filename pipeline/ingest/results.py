"""trial_results.csv and participant_list.csv: per-trial and per-participant metadata."""

from __future__ import annotations

import dataclasses
import io
import math

import pyarrow as pa
import pyarrow.csv as pacsv

from pipeline.dataset import BLOCKS, OUTCOMES
from pipeline.errors import SourceError
from pipeline.ingest.faults import Fault

RESULTS_COLUMNS = (
    "trial_num",
    "block_num",
    "trial_num_in_block",
    "type",
    "shared_trial",
    "trial_name",
    "start_pos_x",
    "start_time",
    "end_time",
    "start_moved_time",
    "target_reached_time",
    "outcome",
)
_TIMES = ("start_time", "end_time", "start_moved_time", "target_reached_time")


@dataclasses.dataclass(frozen=True)
class Participant:
    handedness: str | None
    age: float | None
    gender: str | None


def _read_text_table(raw: bytes) -> pa.Table:
    """All columns as strings, empty fields as ''."""
    head = raw.replace(b"\r", b"").split(b"\n", 1)[0].decode("utf-8", "replace").split(",")
    return pacsv.read_csv(
        io.BytesIO(raw),
        convert_options=pacsv.ConvertOptions(
            column_types={name: pa.string() for name in head}, strings_can_be_null=False
        ),
    )


def read_participants(raw: bytes, member: str) -> dict[str, Participant]:
    """participant_list.csv -> {ppid: Participant}; raise SourceError if unreadable."""
    try:
        rows = _read_text_table(raw).to_pylist()
    except pa.ArrowInvalid as exc:
        raise SourceError(f"{member}: not a readable CSV ({exc})") from None
    needed = {"ppid", "handedness", "gender", "age"}
    if rows and not needed <= set(rows[0]):
        raise SourceError(f"{member}: expected columns {sorted(needed)}, found {sorted(rows[0])}")
    out = {}
    for row in rows:
        age = _float_or_none(row["age"])
        out[row["ppid"]] = Participant(row["handedness"] or None, age, row["gender"] or None)
    return out


def _float_or_none(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


@dataclasses.dataclass(frozen=True)
class ResultsRow:
    """The fields of one trial_results.csv row that the tables keep (None: empty field)."""

    trial: int
    line: int  # 1-based line in trial_results.csv
    values: dict  # TRIALS column -> value
    fault: Fault | None


def parse_results(raw: bytes, member: str) -> tuple[dict[int, ResultsRow], list[str]]:
    """Rows of one trial_results.csv keyed by trial number, plus file-level problems.

    A row that cannot be keyed (no integer trial_num) is reported as a problem; a keyed but
    malformed row carries a `bad_results_row` fault.
    """
    try:
        table = _read_text_table(raw)
    except pa.ArrowInvalid as exc:
        return {}, [f"{member}: not a readable CSV ({exc})"]
    missing = [c for c in RESULTS_COLUMNS if c not in table.column_names]
    if missing:
        return {}, [f"{member}: missing column(s) {missing}"]
    rows: dict[int, ResultsRow] = {}
    problems: list[str] = []
    for i, row in enumerate(table.select(list(RESULTS_COLUMNS)).to_pylist()):
        line = i + 2
        try:
            trial = int(row["trial_num"])
        except ValueError:
            problems.append(
                f"{member} line {line}: trial_num {row['trial_num']!r} is not an integer"
            )
            continue
        if trial in rows:
            problems.append(
                f"{member} line {line}: trial_num {trial} repeats line {rows[trial].line}"
            )
            continue
        values, fault = _row_values(row, f"{member} line {line}")
        rows[trial] = ResultsRow(trial, line, values, fault)
    return rows, problems


def _row_values(row: dict, where: str) -> tuple[dict, Fault | None]:
    problems = []
    values: dict = {"outcome": row["outcome"] or None, "trial_type": row["type"] or None}
    try:
        block_num = int(row["block_num"])
        values["block_num"] = block_num
        values["block"] = BLOCKS.get(block_num)
        if values["block"] is None:
            problems.append(f"block_num {block_num} is not one of {sorted(BLOCKS)}")
        elif (block_num == 1) != (row["type"] == "practice"):
            problems.append(f"type {row['type']!r} does not match block_num {block_num}")
    except ValueError:
        values["block_num"] = values["block"] = None
        problems.append(f"block_num {row['block_num']!r} is not an integer")
    try:
        values["trial_num_in_block"] = int(row["trial_num_in_block"])
    except ValueError:
        values["trial_num_in_block"] = None
    values["shared_trial"] = {"True": True, "False": False}.get(row["shared_trial"])
    values["trial_name"] = row["trial_name"] or None
    values["start_pos_x"] = _float_or_none(row["start_pos_x"])
    for name in _TIMES:
        key = "results_" + name if name in ("start_time", "end_time") else name
        values[key] = _float_or_none(row[name])
    if row["outcome"] not in OUTCOMES:
        problems.append(f"outcome {row['outcome']!r} is not one of {sorted(OUTCOMES)}")
    fault = Fault("bad_results_row", f"{where}: " + "; ".join(problems)) if problems else None
    return values, fault
