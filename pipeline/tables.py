"""Reading a stage's table at the boundary of the next: the file checked against its
declared schema (`pipeline.schemas`), every problem one HlpError naming the file."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pipeline import schemas
from pipeline.errors import HlpError, SchemaError, SourceError


def read(path: str | Path, schema: pa.Schema, filters=None, columns=None) -> pa.Table:
    """The Parquet table at `path`, validated against `schema` (only `columns`, if given)."""
    path = Path(path)
    if not path.is_file():
        raise SourceError(f"{path} does not exist: {path.parent} is not the expected output")
    try:
        table = pq.read_table(path, filters=filters, columns=columns)
    except (pa.ArrowInvalid, OSError, KeyError) as exc:
        _refuse_missing(path, columns)
        raise HlpError(f"{path}: not a readable Parquet file ({exc})") from None
    expected = schema if columns is None else pa.schema([schema.field(c) for c in columns])
    schemas.validate(table, expected, str(path))
    return table


def _refuse_missing(path: Path, columns) -> None:
    """SchemaError naming the requested columns the file lacks, if it is readable at all."""
    try:
        present = set(pq.read_schema(path).names)
    except (pa.ArrowInvalid, OSError):
        return
    missing = [c for c in columns or () if c not in present]
    if missing:
        names = ", ".join(f"'{c}'" for c in missing)
        raise SchemaError(f"{path}: missing column {names}")


def refuse_duplicates(table: pa.Table, keys: list[str], path: str | Path) -> None:
    """HlpError if two rows share the `keys`, naming the file and one such key."""
    counts = table.group_by(keys).aggregate([([], "count_all")])
    dup = counts.filter(pc.greater(counts["count_all"], 1))
    if dup.num_rows:
        first = dup.slice(0, 1).to_pylist()[0]
        key = ", ".join(f"{k}={first[k]!r}" for k in keys)
        raise HlpError(f"{path}: {dup.num_rows} duplicated key(s) ({', '.join(keys)}), e.g. {key}")
