"""Reading an ingest output (data/ingested) in the later stages: the one owner of that view.

Every table is checked at this boundary against its schema (`pipeline.schemas`); a trial
listed twice, or a frame twice within a trial, is refused (HlpError naming the file and the
key) rather than silently duplicating learner examples; frames come back sorted by
(trial, frame) whatever order the file holds them in.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from pipeline import schemas, tables
from pipeline.dataset import BODIES
from pipeline.errors import HlpError, SourceError


def _read(path: Path, schema: pa.Schema, filters=None, columns=None) -> pa.Table:
    if not path.exists():
        raise SourceError(f"{path} does not exist: {path.parent} is not an ingest output")
    return tables.read(path, schema, filters, columns)


def trials(ingest_dir: str | Path) -> pa.Table:
    """trials.parquet, one row per (participant, trial), validated."""
    path = Path(ingest_dir) / "trials.parquet"
    table = _read(path, schemas.TRIALS)
    tables.refuse_duplicates(table, ["participant", "trial"], path)
    return table


def objects(ingest_dir: str | Path, participant: str | None = None) -> pa.Table:
    """objects.parquet (all participants, or one), validated."""
    filters = None if participant is None else [("participant", "=", participant)]
    return _read(Path(ingest_dir) / "objects.parquet", schemas.OBJECTS, filters)


def interactions(ingest_dir: str | Path, participant: str | None = None) -> pa.Table:
    """interactions.parquet (all participants, or one), validated."""
    filters = None if participant is None else [("participant", "=", participant)]
    return _read(Path(ingest_dir) / "interactions.parquet", schemas.INTERACTIONS, filters)


def frames(
    ingest_dir: str | Path,
    participant: str,
    trials_: list[int] | None = None,
    columns: list[str] | None = None,
) -> pa.Table:
    """A participant's frames (of `trials_`, or all; only `columns` and the trial and frame
    keys, if given), validated, sorted by (trial, frame); a repeated (trial, frame) is
    refused."""
    path = Path(ingest_dir) / "frames" / f"{participant}.parquet"
    filters = None if trials_ is None else [("trial", "in", sorted(trials_))]
    if columns is not None:
        columns = list(dict.fromkeys(["trial", "frame", *columns]))
    table = _read(path, schemas.FRAMES, filters, columns)
    table = table.sort_by([("trial", "ascending"), ("frame", "ascending")])
    if table.num_rows > 1:
        t, f = (table.column(c).to_numpy() for c in ("trial", "frame"))
        same = (t[1:] == t[:-1]) & (f[1:] == f[:-1])
        if same.any():
            k = int(np.argmax(same))
            raise HlpError(
                f"{path}: frame {int(f[k])} of trial {int(t[k])} appears more than once "
                f"({int(same.sum())} repeated frames)"
            )
    return table


def trial_frames(ingest_dir: str | Path, participant: str, trial: int) -> pa.Table:
    """The frames of one trial, sorted by frame."""
    return frames(ingest_dir, participant, [trial])


def body_tracks(table: pa.Table, mirror: bool = False):
    """Per body: positions (n, 3) [m, Unity; NaN where absent] and yaw rot_y (n,) [deg];
    x and yaw negated when `mirror`."""
    sign = -1.0 if mirror else 1.0
    bodies, yaw = {}, {}
    for key in BODIES.values():
        cols = [table.column(f"{key}_pos_{a}").to_numpy(zero_copy_only=False) for a in "xyz"]
        xyz = np.column_stack(cols).astype(np.float64)
        xyz[:, 0] *= sign
        bodies[key] = xyz
        yaw[key] = sign * table.column(f"{key}_rot_y").to_numpy(zero_copy_only=False)
    return bodies, yaw
