"""Parse many small CSV files of one shape in a single pyarrow call, with exact diagnostics.

The dataset is ~33,000 small files; pyarrow's per-call overhead dominates when they are
read one by one. Here the bodies (rows without header) of all files of one shape are joined
and parsed at once, then sliced back per file. Only when that fails, or a value is not a
finite number, are the files read one by one, and only the faulty ones line by line, to name
the file, line and column at fault.
"""

from __future__ import annotations

import dataclasses
import io

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from pipeline.ingest.faults import Fault, TrialFault


@dataclasses.dataclass(frozen=True)
class CsvFile:
    """One CSV file split into its header and body.

    Attributes:
        member: path of the file in the source, for messages.
        header: the first line, without line ending.
        body: the data rows, each ending in '\\n', carriage returns removed.
        n_rows: number of data rows.
    """

    member: str
    header: str
    body: bytes
    n_rows: int


_BOM = b"\xef\xbb\xbf"


def split_csv(member: str, raw: bytes) -> CsvFile:
    """Split a raw CSV file; raise TrialFault if it is empty or has no header line.

    Harmless formatting is read, not refused: Windows line endings, a UTF-8 byte-order
    mark, blank lines before the header, blank (or whitespace-only) lines after the data
    or between rows, a missing final line ending."""
    raw = raw.replace(b"\r", b"")
    if raw.startswith(_BOM):
        raw = raw[len(_BOM) :]
    raw = raw.lstrip(b" \t\n")
    if not raw.strip():
        raise TrialFault("bad_csv", f"{member}: empty file")
    nl = raw.find(b"\n")
    if nl < 0:
        return CsvFile(member, raw.decode("utf-8", "replace"), b"", 0)
    body = raw[nl + 1 :]
    if body and not body.endswith(b"\n"):
        body += b"\n"
    last = body[-64:].rsplit(b"\n", 2)[-2] if body else b"x"
    if b"\n\n" in body or body.startswith(b"\n") or not last.strip():
        body = b"".join(line + b"\n" for line in body.split(b"\n") if line.strip())
    return CsvFile(member, raw[:nl].decode("utf-8", "replace"), body, body.count(b"\n"))


def _read(buf: bytes, schema: pa.Schema) -> pa.Table:
    return pacsv.read_csv(
        io.BytesIO(buf),
        read_options=pacsv.ReadOptions(
            column_names=schema.names, use_threads=False, block_size=1 << 26
        ),
        parse_options=pacsv.ParseOptions(ignore_empty_lines=False),
        convert_options=pacsv.ConvertOptions(
            column_types=schema,
            null_values=[""],
            strings_can_be_null=False,
            quoted_strings_can_be_null=False,
        ),
    )


def _bad_rows(table: pa.Table, numeric: list[str], nullable: frozenset[str]) -> np.ndarray:
    """Boolean mask of rows with a null or non-finite value in a checked numeric column."""
    bad = np.zeros(table.num_rows, dtype=bool)
    for name in numeric:
        col = table.column(name)
        values = col.to_numpy(zero_copy_only=False)
        if name in nullable:
            with np.errstate(invalid="ignore"):
                bad |= np.isinf(values)  # nulls (NaN from to_numpy) are allowed here
            bad |= np.isnan(values) & ~np.asarray(col.is_null())  # a literal NaN
        else:
            bad |= ~np.isfinite(values)
    return bad


def diagnose(
    file: CsvFile,
    schema: pa.Schema,
    numeric_text: tuple[str, ...] = (),
    nullable: frozenset[str] = frozenset(),
) -> Fault:
    """Find the first faulty line of `file` (slow path; only for files known to be bad)."""
    n = len(schema)
    numeric = {f.name for f in schema if pa.types.is_floating(f.type)} | set(numeric_text)
    for i, line in enumerate(file.body.split(b"\n")[: file.n_rows]):
        lineno = i + 2  # 1-based, after the header
        fields = line.split(b",")
        if len(fields) != n:
            return Fault(
                "bad_csv",
                f"{file.member} line {lineno}: {len(fields)} fields, expected {n} "
                f"({','.join(schema.names)}); truncated?",
            )
        for name, value in zip(schema.names, fields, strict=True):
            if name not in numeric:
                continue
            text = value.decode("utf-8", "replace")
            if not text:
                if name in nullable:
                    continue
                return Fault("bad_value", f"{file.member} line {lineno}: '{name}' is empty")
            try:
                number = float(text)
            except ValueError:
                return Fault(
                    "bad_value", f"{file.member} line {lineno}: '{name}' = {text!r} is not a number"
                )
            if not np.isfinite(number):
                return Fault(
                    "bad_value", f"{file.member} line {lineno}: '{name}' = {text!r} is not finite"
                )
    return Fault("bad_csv", f"{file.member}: could not be parsed as {','.join(schema.names)}")


@dataclasses.dataclass(frozen=True)
class ParsedBatch:
    """The good rows of a batch of files, and where each file's rows are.

    Attributes:
        table: all rows of the files that parsed, concatenated in file order.
        parts: per input file, `(start, n_rows)` into `table`, or the Fault that rejects it.
        values: the `numeric_text` columns of `table` as float64 arrays.
    """

    table: pa.Table
    parts: list[tuple[int, int] | Fault]
    values: dict[str, np.ndarray]


def parse_many(
    files: list[CsvFile],
    schema: pa.Schema,
    numeric_text: tuple[str, ...] = (),
    nullable: frozenset[str] = frozenset(),
) -> ParsedBatch:
    """Parse same-shaped CSV bodies in one call; fall back to per-file parsing on a fault.

    Args:
        files: the files, already split.
        schema: column names and types of the body.
        numeric_text: string columns that must hold finite numbers (kept as text, e.g. for
            the MCAP copy, and checked here).
        nullable: float columns that may be empty (null); every other float column, and every
            `numeric_text` column, must be a finite number.
    """
    numeric = [f.name for f in schema if pa.types.is_floating(f.type)]

    def bad_rows(table: pa.Table) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        bad = _bad_rows(table, numeric, nullable)
        values = {}
        for name in numeric_text:
            try:
                values[name] = table.column(name).cast(pa.float64()).to_numpy()
            except pa.ArrowInvalid:
                return np.ones(table.num_rows, dtype=bool), {}
            bad |= ~np.isfinite(values[name])
        return bad, values

    counts = np.array([f.n_rows for f in files], dtype=np.int64)
    try:
        table = _read(b"".join(f.body for f in files), schema)
        if table.num_rows != counts.sum():
            raise pa.ArrowInvalid("row count mismatch")
        bad, values = bad_rows(table)
    except pa.ArrowInvalid:
        table = None
    if table is not None and not bad.any():
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        parts = [(int(a), int(n)) for a, n in zip(starts, counts, strict=True)]
        return ParsedBatch(table, parts, values)

    # Slow path: one file at a time, then line by line for the faulty ones.
    good: list[pa.Table] = []
    parts: list[tuple[int, int] | Fault] = []
    start = 0
    for f in files:
        try:
            part = _read(f.body, schema) if f.n_rows else schema.empty_table()
            ok = part.num_rows == f.n_rows and not bad_rows(part)[0].any()
        except pa.ArrowInvalid:
            ok = False
        if ok:
            good.append(part)
            parts.append((start, f.n_rows))
            start += f.n_rows
        else:
            parts.append(diagnose(f, schema, numeric_text, nullable))
    table = pa.concat_tables(good).combine_chunks() if good else schema.empty_table()
    return ParsedBatch(table, parts, bad_rows(table)[1])
