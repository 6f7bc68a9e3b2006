"""Timing figures of a run, kept out of the tracked reports so that a rerun with the same
inputs does not change them: `<reports>/timings/<stage>.json`, ignored by git, not a DVC
output."""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.atomic import atomic_file


def write(reports_dir: str | Path, stage: str, figures: dict) -> Path:
    """Write a stage's timing figures (seconds, milliseconds, rates); return the path."""
    path = Path(reports_dir) / "timings" / f"{stage}.json"
    with atomic_file(path) as tmp:
        tmp.write_text(json.dumps(figures, indent=2, allow_nan=False) + "\n")
    return path
