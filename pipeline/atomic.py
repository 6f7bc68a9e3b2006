"""Stage outputs that never lose data: claimed, written aside, then swapped in.

- `claim(out, stage, inputs)`: before any work, refuse an `--out` that is an existing file,
  one of the stage's inputs or a folder holding one, or a non-empty folder that is not a
  previous output of the same stage (outputs carry a `.hlp-output.json` manifest); check
  that it can be written; take a lock so that a second run writing the same `--out` stops
  with a one-line message instead of racing; sweep the temporaries of killed runs.
- `atomic_dir(out, stage)`: yield a fresh temporary sibling that replaces `out` when the
  block succeeds (manifest included). `atomic_file(path)`: the same for one file.

An output named through a symlink is written behind the link (the link stays, its target
is replaced). A killed run leaves only `.NAME.tmp-PID` / `.NAME.old-PID` siblings, never
an output that looks complete; the next run removes those whose process is gone.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import inspect
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from pipeline.errors import OutputError

MANIFEST = ".hlp-output.json"
_LEFTOVER = re.compile(r"^\.(?P<name>.+)\.(?:tmp|old)-(?P<pid>\d+)$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return pid != 0


def sweep_leftovers(path: Path) -> list[Path]:
    """Remove `.NAME.tmp-PID` and `.NAME.old-PID` siblings of `path` whose process is gone."""
    removed = []
    parent = path.parent
    if not parent.is_dir():
        return removed
    for entry in parent.iterdir():
        m = _LEFTOVER.match(entry.name)
        if not m or m["name"] != path.name or _alive(int(m["pid"])):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        removed.append(entry)
    return removed


def check_out(out: str | Path, stage: str, inputs: Iterable[str | Path] = ()) -> Path:
    """`out` resolved if a stage may replace it, else OutputError with the reason."""
    path = Path(out).resolve()
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out {out} is an existing file; give a folder for `hlp {stage}`")
    for item in inputs:
        src = Path(item).resolve()
        if path == src or path in src.parents or src in path.parents:
            raise OutputError(
                f"--out {out} is, holds or lies in the input {item}; choose another folder"
            )
    if path.is_dir() and any(path.iterdir()):
        owner = output_owner(path)
        if owner is None:
            raise OutputError(
                f"--out {out} is a non-empty folder that is not an output of `hlp {stage}` "
                f"(no {MANIFEST}); give an empty or new folder"
            )
        if owner != stage:
            raise OutputError(f"--out {out} is an output of `hlp {owner}`, not of `hlp {stage}`")
    _writable(path, out)
    return path


def output_owner(folder: Path) -> str | None:
    """The stage whose output `folder` is (its manifest), or None."""
    try:
        owner = json.loads((Path(folder) / MANIFEST).read_text()).get("stage")
    except (OSError, ValueError, AttributeError):
        return None
    return owner if isinstance(owner, str) else None


def check_file(path: str | Path, option: str) -> Path:
    """A file a stage will write (`--rrd`): not a folder, its folder writable; OutputError."""
    target = Path(path)
    if target.is_dir():
        raise OutputError(f"{option} {path} is a folder; expected a file path")
    _writable(target.resolve(), path, option)
    return target


def check_folder(path: str | Path, option: str) -> Path:
    """A shared folder a stage writes files into (`--reports`): a folder, or creatable."""
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise OutputError(f"{option} {path} is a file; expected a folder")
    _writable(target.resolve() / ".probe", path, option)
    return target


def _writable(path: Path, shown, option: str = "--out") -> None:
    """OutputError unless `path`'s folder exists and is writable or can be made in its
    nearest existing ancestor; nothing is created (a refused run leaves no folders)."""
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{option} {shown}: cannot write in {parent}: a file, not a folder")
    try:
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".hlp-probe-"):
            pass
    except OSError as exc:
        raise OutputError(f"{option} {shown}: cannot write in {parent} ({exc.strerror})") from None


@contextlib.contextmanager
def claim(out: str | Path, stage: str, inputs: Iterable[str | Path] = ()) -> Iterator[Path]:
    """Check `out` (check_out), lock it for this run, sweep leftovers of killed runs."""
    path = check_out(out, stage, inputs)
    path.parent.mkdir(parents=True, exist_ok=True)  # checked: a fresh clone has no data/
    lock_path = path.with_name(f".{path.name}.lock")
    with open(lock_path, "a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputError(f"--out {out}: another `hlp` run is writing it") from None
        try:
            sweep_leftovers(path)
            yield path
        finally:
            lock_path.unlink(missing_ok=True)
            fcntl.flock(handle, fcntl.LOCK_UN)


def claims(stage: str, out: str, inputs: tuple[str, ...] = ()):
    """Decorate a stage's `run`: its `out` argument is claimed (`claim`) for the call, its
    `inputs` arguments (paths, or lists of paths) protected from it."""

    def wrap(fn):
        signature = inspect.signature(fn)

        @functools.wraps(fn)
        def claimed(*args, **kwargs):
            bound = signature.bind(*args, **kwargs)
            protected = []
            for name in inputs:
                value = bound.arguments.get(name)
                if value is not None:
                    many = isinstance(value, list | tuple)
                    protected += list(value) if many else [value]
            with claim(bound.arguments[out], stage, protected):
                return fn(*args, **kwargs)

        return claimed

    return wrap


def _behind_link(path: Path) -> Path:
    """`path`, or the target of the symlink(s) it names (the output goes behind the link)."""
    return path.resolve() if path.is_symlink() else path


@contextlib.contextmanager
def atomic_dir(path: str | Path, stage: str | None = None) -> Iterator[Path]:
    """Yield a fresh temporary directory that replaces `path` when the block succeeds; with
    `stage`, it carries the manifest that marks it as that stage's output."""
    path = _behind_link(Path(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        yield tmp
        if stage is not None:
            (tmp / MANIFEST).write_text(json.dumps({"stage": stage}) + "\n")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = path.with_name(f".{path.name}.old-{os.getpid()}")
    if path.exists():
        path.rename(old)
    tmp.rename(path)
    shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def atomic_file(path: str | Path) -> Iterator[Path]:
    """Yield a temporary file path that replaces `path` when the block succeeds."""
    path = _behind_link(Path(path))
    if path.is_dir():
        raise OutputError(f"{path} is a folder; expected a file path")
    path.parent.mkdir(parents=True, exist_ok=True)
    sweep_leftovers(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
