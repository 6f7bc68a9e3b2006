"""The dataset as distributed: a zip archive or the same tree unpacked in a folder.

Both give the same view: member paths relative to the dataset root (the folder holding
`participant_list.csv`, e.g. `sub_01/T025/movement/HandTracker_movement_T025.csv`) and their
bytes. A `SourceSpec` is a small picklable description, so that worker processes can reopen
the source themselves.
"""

from __future__ import annotations

import dataclasses
import os
import zipfile
from pathlib import Path

from pipeline.errors import SourceError

ROOT_MARKER = "participant_list.csv"


@dataclasses.dataclass(frozen=True)
class SourceSpec:
    """Where the dataset lies: `path` (zip or folder) and the root prefix inside it."""

    path: str
    kind: str  # "zip" | "dir"
    root: str  # prefix of the dataset root inside the source, "" or e.g. "dataset/"


class DatasetSource:
    """Read-only access to the members of a dataset source."""

    def __init__(self, spec: SourceSpec):
        self.spec = spec
        self._zip = zipfile.ZipFile(spec.path) if spec.kind == "zip" else None
        self._sizes: dict[str, int] = {}
        if self._zip is not None:
            n = len(spec.root)
            for info in self._zip.infolist():
                if not info.is_dir() and info.filename.startswith(spec.root):
                    self._sizes[info.filename[n:]] = info.file_size
        else:
            base = Path(spec.path) / spec.root
            for dirpath, _dirs, files in os.walk(base):
                rel = os.path.relpath(dirpath, base)
                for name in files:
                    member = name if rel == "." else f"{rel}/{name}".replace(os.sep, "/")
                    self._sizes[member] = os.path.getsize(os.path.join(dirpath, name))

    @property
    def members(self) -> dict[str, int]:
        """Member path -> uncompressed size in bytes."""
        return self._sizes

    def read(self, member: str) -> bytes:
        """Bytes of one member (a path relative to the dataset root)."""
        if self._zip is not None:
            return self._zip.read(self.spec.root + member)
        return (Path(self.spec.path) / self.spec.root / member).read_bytes()

    def close(self) -> None:
        if self._zip is not None:
            self._zip.close()


def open_spec(path: str | os.PathLike) -> SourceSpec:
    """Describe the source at `path`; raise SourceError with one clear line if unusable."""
    p = Path(path)
    if not p.exists():
        raise SourceError(f"source '{p}' does not exist")
    if p.is_dir():
        for root in ("", "dataset/"):
            if (p / root / ROOT_MARKER).is_file():
                return SourceSpec(str(p.resolve()), "dir", root)
        raise SourceError(
            f"source folder '{p}' holds no dataset: expected {ROOT_MARKER} in it or in dataset/"
        )
    if not zipfile.is_zipfile(p):
        raise SourceError(f"source '{p}' is neither a folder nor a zip archive")
    try:
        with zipfile.ZipFile(p) as zf:
            names = zf.namelist()
    except (zipfile.BadZipFile, OSError) as exc:
        raise SourceError(f"source '{p}' is not a readable zip archive ({exc})") from None
    roots = sorted((n[: -len(ROOT_MARKER)] for n in names if n.endswith(ROOT_MARKER)), key=len)
    if not roots or roots[0].count("/") > 1:
        raise SourceError(
            f"zip '{p}' holds no dataset: expected {ROOT_MARKER} at its top or under one folder"
        )
    return SourceSpec(str(p.resolve()), "zip", roots[0])
