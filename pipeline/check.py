"""`hlp check`: a reproduced run's headline numbers against the committed ones.

Ingest and segment are byte-identical on any x86-64 machine with the lock (`dvc status`
shows it through dvc.lock's hashes). Downstream, floating-point learners (BLAS, LAPACK)
make byte identity impractical, so this compares numbers instead: every integer exactly,
every other number within `tolerance` (absolute; 0.001 by default, Table I's 3 decimals).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

from pipeline.errors import HlpError

# The headline numbers of the tracked reports (dvc.yaml's metrics and Table I).
FILES = (
    "reports/table1_metrics.json",
    "reports/generalisation_metrics.json",
    "reports/robot_metrics.json",
    "reports/scene_heldout_metrics.json",
    "reports/table1.json",
)
TABLE1_KEYS = ("table1", "learned_selection")  # table1.json: only these sections' numbers


def flatten(data, prefix: str = "") -> Iterator[tuple[str, object]]:
    """(dotted key, leaf) of a nested JSON value."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from flatten(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from flatten(v, f"{prefix}[{i}]")
    else:
        yield prefix, data


def headline(name: str, data) -> dict[str, object]:
    """The numbers of one file that `check` compares (a JSON object, or HlpError)."""
    if not isinstance(data, dict):
        raise HlpError(f"{name}: a JSON {type(data).__name__}, expected an object of numbers")
    if name.endswith("table1.json"):
        data = {
            mode: {k: r[k] for k in TABLE1_KEYS if k in r}
            for mode, r in data.get("modes", {}).items()
        }
    return dict(flatten(data))


def compare(committed: dict, reproduced: dict, tolerance: float) -> list[dict]:
    """One row per key of either side: both values, their difference and whether it holds
    (integers and strings equal, other numbers within `tolerance`)."""
    rows = []
    for key in sorted(set(committed) | set(reproduced)):
        a, b = committed.get(key), reproduced.get(key)
        if key not in committed or key not in reproduced:
            holds, diff = False, None
        elif _number(a) and _number(b) and not (isinstance(a, int) and isinstance(b, int)):
            diff = abs(float(a) - float(b))
            # a difference of `tolerance` at the reports' decimals holds (float noise aside)
            holds = diff <= tolerance * (1 + 1e-9) + 1e-12 or (math.isnan(a) and math.isnan(b))
        else:
            holds, diff = a == b, None if a == b else "≠"
        rows.append({"key": key, "committed": a, "reproduced": b, "diff": diff, "holds": holds})
    return rows


def _number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def read_committed(path: str, against: str, repo: Path) -> dict:
    """A file as committed at git revision `against`, or under folder `against`."""
    folder = Path(against)
    if folder.is_dir():
        return _json(
            folder / path, (folder / path).read_text() if (folder / path).exists() else None
        )
    try:
        text = subprocess.run(
            ["git", "show", f"{against}:{path}"],
            cwd=repo,
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        text = None
    return _json(f"{against}:{path}", text)


def _json(name, text: str | None) -> dict:
    if text is None:
        raise HlpError(f"{name} does not exist (give --against a git revision or a folder)")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise HlpError(f"{name}: not JSON ({exc})") from None


def check(against: str, tolerance: float, repo: Path, files=FILES) -> list[dict]:
    """Every headline number of `files` in `repo` against `against`; rows with their file."""
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise HlpError(f"--tolerance {tolerance}: expected a finite number >= 0")
    if not repo.is_dir():
        raise HlpError(f"--repo {repo}: not a folder (a checkout holding reports/)")
    rows = []
    for name in files:
        path = repo / name
        if not path.exists():
            raise HlpError(f"{path} does not exist; run `dvc repro` first")
        committed = headline(name, read_committed(name, against, repo))
        reproduced = headline(name, _json(path, path.read_text()))
        rows += [{"file": name, **r} for r in compare(committed, reproduced, tolerance)]
    return rows


def main(args) -> int:
    """`hlp` check: its options are declared in `pipeline/stages.py`."""
    rows = check(args.against, args.tolerance, Path(args.repo))
    differ = [r for r in rows if not r["holds"]]
    for r in differ if not args.all else rows:
        diff = f"{r['diff']:.4g}" if isinstance(r["diff"], float) else (r["diff"] or "")
        state = "ok" if r["holds"] else "DIFFERS"
        print(f"{state:7} {r['file']}: {r['key']}: committed {r['committed']}, "
              f"reproduced {r['reproduced']} {diff}")  # fmt: skip
    print(
        f"check: {len(rows) - len(differ)} of {len(rows)} headline numbers within "
        f"{args.tolerance} of {args.against}" + (f"; {len(differ)} differ" if differ else ""),
        file=sys.stderr,
    )
    return 1 if differ else 0
