"""Benchmark: the whole `dvc repro` from a fresh clone, each stage timed against its target.

Clones this repository's HEAD beside it (so `../shared` resolves as in the repository),
installs nothing (the current environment runs it, the clone's code first on PYTHONPATH),
runs every stage of dvc.yaml in the pipeline's order with `dvc repro --single-item`, and
prints each stage's wall and CPU seconds (its children's), its target and the ratio, then
the whole run's. `own s` is the time the stage's command reports on its last line (its work,
from after its imports); the rest of the wall time is DVC's (reading dvc.yaml and dvc.lock,
hashing the outputs into its cache) and the interpreter's start-up.

    python benchmarks/bench_repro.py [--keep] [--stages ingest segment ...]

Targets (2 cores, quiet): ingest 12 s, segment 10 s, train 180 s, select + curve 180 s
together, the whole `dvc repro` 20 min.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
TARGETS_S = {"ingest": 12.0, "segment": 10.0, "train": 180.0}
TOGETHER = {("select", "curve"): 180.0}
WHOLE_S = 20 * 60.0


def _order(dvc_yaml: Path) -> list[str]:
    """The stages in dvc.yaml's order (which is the pipeline's: each after its inputs)."""
    return list(yaml.safe_load(dvc_yaml.read_text())["stages"])


_OWN_TIME = re.compile(rb"^\w+(?: \w+)?: .*?([0-9]+\.[0-9]) s$", re.MULTILINE)


def _run(stage: str, cwd: Path) -> tuple[float, float, float | None, int]:
    """(wall s, children's CPU s, the command's own s, exit code) of
    `dvc repro --single-item <stage>`."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": str(cwd)}  # the clone's code, not an editable install's
    done = subprocess.run(
        ["dvc", "repro", "--single-item", stage],
        cwd=cwd,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    own = _OWN_TIME.findall(done.stderr)
    return wall, cpu, float(own[-1]) if own else None, done.returncode


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", action="store_true", help="keep the clone")
    ap.add_argument("--stages", nargs="*", default=None, help="only these (default: all)")
    args = ap.parse_args()
    clone = Path(tempfile.mkdtemp(prefix="bench-repro-", dir=REPO.parent))
    try:
        subprocess.run(["git", "clone", "-q", str(REPO), str(clone)], check=True)
        stages = args.stages or _order(clone / "dvc.yaml")
        times: dict[str, float] = {}
        print(f"fresh clone of {REPO.name} HEAD in {clone}", flush=True)
        print(
            f"{'stage':10s} {'wall s':>8s} {'cpu s':>8s} {'target s':>9s} {'ratio':>6s} "
            f"{'own s':>7s} {'dvc+start s':>11s}"
        )
        for stage in stages:
            wall, cpu, own, code = _run(stage, clone)
            times[stage] = wall
            target = TARGETS_S.get(stage)
            ratio = f"{wall / target:6.2f}" if target else "     -"
            shown = f"{target:9.0f}" if target else "        -"
            split = f"{own:7.1f} {wall - own:11.1f}" if own is not None else f"{'?':>7s} {'?':>11s}"
            print(f"{stage:10s} {wall:8.1f} {cpu:8.1f} {shown} {ratio} {split}", flush=True)
            if code:
                print(f"dvc repro {stage} failed (exit {code})", file=sys.stderr)
                return code
        for group, target in TOGETHER.items():
            if all(s in times for s in group):
                total = sum(times[s] for s in group)
                print(f"{' + '.join(group):10s} {total:8.1f} {'':8s} {target:9.0f} "
                      f"{total / target:6.2f}")  # fmt: skip
        whole = sum(times.values())
        print(f"{'whole':10s} {whole:8.1f} {'':8s} {WHOLE_S:9.0f} {whole / WHOLE_S:6.2f}")
    finally:
        if not args.keep:
            shutil.rmtree(clone, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
