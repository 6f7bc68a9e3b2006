"""The dataset as distributed: a zip archive or the same tree unpacked in a folder, or
several of them (a dataset delivered in parts, e.g. the full archive and the unstructured
part).

All give the same view: member paths relative to the dataset root (the folder holding
`participant_list.csv`, e.g. `sub_01/T025/movement/HandTracker_movement_T025.csv`) and their
bytes. Parts are overlaid: a participant may appear in several, and the rows of their
`trial_results.csv` (and of `participant_list.csv`) are united; a file in two parts must be
identical in both, and so must a trial's row, or the source is refused naming both parts.
A `SourceSpec` is a small picklable description, so that worker processes can reopen the
source themselves.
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
    """Where the dataset lies: `path` (zip or folder) and the root prefix inside it; or
    `parts`, several such sources read as one."""

    path: str
    kind: str  # "zip" | "dir" | "parts"
    root: str  # prefix of the dataset root inside the source, "" or e.g. "dataset/"
    parts: tuple[SourceSpec, ...] = ()


UNITED = ("trial_results.csv", ROOT_MARKER)  # CSVs whose rows the parts unite


def DatasetSource(spec: SourceSpec):
    """Read-only access to the members of a dataset source (one part, or several)."""
    return PartsSource(spec) if spec.kind == "parts" else _OneSource(spec)


class _OneSource:
    """Read-only access to the members of one zip or folder."""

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


class PartsSource:
    """Several parts read as one dataset (see the module docstring)."""

    def __init__(self, spec: SourceSpec):
        self.spec = spec
        self._parts = [_OneSource(p) for p in spec.parts]
        self._holders: dict[str, list[int]] = {}
        for k, part in enumerate(self._parts):
            for member in part.members:
                self._holders.setdefault(member, []).append(k)
        self._sizes = {m: self._parts[h[0]].members[m] for m, h in self._holders.items()}

    @property
    def members(self) -> dict[str, int]:
        return self._sizes

    def read(self, member: str) -> bytes:
        holders = self._holders[member]
        blobs = [self._parts[k].read(member) for k in holders]
        if len(blobs) == 1:
            return blobs[0]
        if member.rsplit("/", 1)[-1] in UNITED:
            return _unite(member, blobs, [self.spec.parts[k].path for k in holders])
        if any(b != blobs[0] for b in blobs[1:]):
            where = " and ".join(self.spec.parts[k].path for k in holders)
            raise SourceError(f"{member} differs between the parts {where}")
        return blobs[0]

    def close(self) -> None:
        for part in self._parts:
            part.close()


def _unite(member: str, blobs: list[bytes], paths: list[str]) -> bytes:
    """The rows of one CSV held by several parts, united: the header must agree; a row keyed
    by its first field that appears in several parts must be the same in each."""
    header, rows, seen = None, [], {}
    key_field = "trial_num" if member.endswith("trial_results.csv") else None
    for blob, path in zip(blobs, paths, strict=True):
        lines = blob.decode("utf-8", errors="replace").splitlines()
        if not lines:
            continue
        if header is None:
            header = lines[0]
        elif lines[0] != header:
            raise SourceError(f"{member}: the parts {paths[0]} and {path} have other columns")
        names = header.split(",")
        k = names.index(key_field) if key_field in names else 0
        for line in lines[1:]:
            if not line.strip():
                continue
            key = line.split(",")[k]
            if key in seen:
                if seen[key][0] != line:
                    raise SourceError(
                        f"{member}: {key_field or names[0]} {key} differs between the parts "
                        f"{seen[key][1]} and {path}"
                    )
                continue
            seen[key] = (line, path)
            rows.append(line)
    return ("\n".join([header or "", *rows]) + "\n").encode()


def open_spec(path) -> SourceSpec:
    """Describe the source at `path` (or the parts at a list of paths); SourceError with
    one clear line if unusable."""
    if isinstance(path, list | tuple):
        if len(path) == 1:
            return open_spec(path[0])
        if not path:
            raise SourceError("no source given")
        parts = tuple(open_spec(p) for p in path)
        if len({p.path for p in parts}) < len(parts):
            raise SourceError(f"a source part is given twice: {[str(p) for p in path]}")
        return SourceSpec(" + ".join(p.path for p in parts), "parts", "", parts)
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
