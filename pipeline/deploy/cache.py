"""The deploy sweep's results cache: one JSON file per finished run, named by its key.

A run's key hashes everything its result depends on: the scene (as data), the method, the
optimiser's and the world's parameters, the trained models (for HLP), the installed
physics (MuJoCo, dm_control) and the source of the code that simulates and plans. A killed
sweep resumes where it stopped; a sweep with more scenes reuses the finished ones; a change
to any of those inputs misses the cache, so a stale result is never served.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from importlib import metadata
from pathlib import Path

import mujoco

import pipeline
from pipeline import schemas
from pipeline.errors import InputError

# Source that a run's result depends on (relative to the package): the simulation for every
# method, and the planner and the models' adapter for HLP.
CODE = {
    "sto": ("deploy",),
    "corridor": ("deploy",),
    "line": ("deploy",),
    "hlp": ("deploy", "core", "models.py", "learning/learners.py", "store.py"),
}
# Modules of deploy/ that only report: editing them does not invalidate results.
REPORTING = {"run.py", "report.py", "verdicts.py", "markdown.py", "plots.py", "stats.py",
             "view.py", "cache.py"}  # fmt: skip


def _digest(*parts: bytes) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(len(p).to_bytes(8, "little"))
        h.update(p)
    return h.hexdigest()


def code_fingerprint(method: str) -> str:
    """Hash of the source files a method's results depend on (CODE) and the physics
    libraries' versions."""
    root = Path(pipeline.__file__).parent
    files = []
    for entry in CODE[method]:
        path = root / entry
        found = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        files += [f for f in found if not (f.parent.name == "deploy" and f.name in REPORTING)]
    parts = [f"{f.relative_to(root)}".encode() + f.read_bytes() for f in files]
    versions = f"mujoco {mujoco.__version__} dm_control {metadata.version('dm-control')}".encode()
    return _digest(versions, *parts)


def folder_fingerprint(folder: str | Path) -> str:
    """Hash of every file in a folder (names and bytes), e.g. a fold's trained models."""
    folder = Path(folder)
    files = sorted(p for p in folder.rglob("*") if p.is_file())
    return _digest(*(f"{f.relative_to(folder)}".encode() + f.read_bytes() for f in files))


def key(scene: dict, method: str, settings: dict, models: str | None, code: str, seed) -> str:
    """The cache key of one run (hex): everything its result depends on, the optimiser's
    seed included."""
    blob = json.dumps(
        {
            "scene": scene,
            "method": method,
            "settings": settings,
            "models": models,
            "code": code,
            "seed": list(seed),
        },
        sort_keys=True,
        allow_nan=False,
    )
    return _digest(blob.encode())[:32]


RECORD = {"key": str, "points": list, "steps": list, "waypoints": list, "labels": list}


def _shape_problem(record, k: str) -> str | None:
    """What is wrong with a cache record, or None: its shape, and its own key against the
    key it was looked up by (a record copied or renamed into another run's place)."""
    if not isinstance(record, dict):
        return f"a {type(record).__name__}, not an object"
    if record.get("row") is None and set(record) == {"key", "row"}:  # a check with nothing to run
        return None if record["key"] == k else f"it is the record of key {record['key']!r}"
    for name, kind in RECORD.items():
        if not isinstance(record.get(name), kind):
            return f"'{name}' missing or not a {kind.__name__}"
    if record["key"] != k:
        return f"it is the record of key {record['key']!r}"
    row = record.get("row")
    if not isinstance(row, dict):
        return "'row' missing or not an object"
    missing = [f for f in schemas.DEPLOY_RUNS.names if f not in row]
    return f"its row lacks {missing}" if missing else None


class ResultCache:
    """A folder of `<key>.json` records, each holding its own key."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        for path in (self.folder, *self.folder.parents):  # the nearest one that exists
            if path.exists():
                if not path.is_dir():
                    raise InputError(f"--cache {self.folder}: {path} is not a folder")
                break

    def _path(self, k: str) -> Path:
        return self.folder / f"{k}.json"

    def get(self, k: str) -> dict | None:
        """The record of key `k`, or None when it is absent; a damaged record (not JSON, not
        the shape `run_task` writes, or another key's) is removed, with a warning naming it,
        to be run again."""
        path = self._path(k)
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            return self._damaged(path, f"not readable JSON: {exc}")
        problem = _shape_problem(record, k)
        return record if problem is None else self._damaged(path, problem)

    @staticmethod
    def _damaged(path: Path, problem: str) -> None:
        print(f"deploy: cache record {path} is damaged ({problem}); running it again",
              file=sys.stderr)  # fmt: skip
        path.unlink(missing_ok=True)
        return None

    def put(self, k: str, record: dict) -> None:
        """Write atomically (a temporary file, then rename), the key inside the record."""
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self._path(k)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"key": k, **record}, allow_nan=False))
        os.replace(tmp, path)

    def sweep_temporaries(self) -> int:
        """Remove temporary files left by killed runs; how many."""
        stale = list(self.folder.glob(".*.tmp")) if self.folder.exists() else []
        for p in stale:
            p.unlink(missing_ok=True)
        return len(stale)
