"""Input folders named on the command line: refused, in one line, when they are missing,
empty or the output of another stage (their `.hlp-output.json` manifest says which)."""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.atomic import MANIFEST, output_owner
from pipeline.errors import SourceError


def input_folder(path: str | Path, option: str, stage: str | None = None) -> Path:
    """`path` if it is a non-empty folder (and, with `stage`, an output of `hlp stage`);
    SourceError naming the option otherwise."""
    folder = Path(path)
    run = f"; run `hlp {stage}` first" if stage else ""
    if not folder.exists():
        raise SourceError(f"{option} {path} does not exist{run}")
    if not folder.is_dir():
        raise SourceError(f"{option} {path} is a file; expected a folder")
    if not any(folder.iterdir()):
        raise SourceError(f"{option} {path} is an empty folder{run}")
    if stage is not None:
        owner = output_owner(folder)
        if owner != stage:
            made = f"an output of `hlp {owner}`" if owner else f"not a stage output (no {MANIFEST})"
            raise SourceError(f"{option} {path} is {made}; expected the output of `hlp {stage}`")
    return folder


def selected_modes(selectors_dir: str | Path) -> set[str]:
    """The modes the select stage made selectors for (its report.json)."""
    path = Path(selectors_dir) / "report.json"
    try:
        modes = json.loads(path.read_text())["modes"]
    except (OSError, ValueError, KeyError, TypeError):
        raise SourceError(
            f"{path}: missing or not the select stage's report; rerun `hlp select`"
        ) from None
    return set(modes)
