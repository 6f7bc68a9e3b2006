"""Stage outputs never lose data: `--out` refuses what it must not replace, a second run on
the same `--out` stops cleanly, killed runs leave no worker and no output that looks
complete, and their leftovers are swept by the next run."""

from __future__ import annotations

import fcntl
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from pipeline.atomic import MANIFEST
from pipeline.cli import main

REPO = Path(__file__).resolve().parents[1]


def _ingest(source, out, *extra) -> list[str]:
    return ["ingest", "--source", str(source), "--out", str(out), "--quiet", *extra]


def _refused(capsys, args, words) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err


def test_out_refuses_a_folder_of_other_data(small_tree, tmp_path, capsys):
    other = tmp_path / "notes"
    other.mkdir()
    (other / "keep.txt").write_text("precious")
    _refused(capsys, _ingest(small_tree, other), "is a non-empty folder that is not an output")
    assert (other / "keep.txt").read_text() == "precious"


def test_out_refuses_the_source_a_folder_holding_it_and_the_cwd(small_tree, tmp_path, capsys):
    before = sorted(p.name for p in small_tree.iterdir())
    _refused(capsys, _ingest(small_tree, small_tree), "is, holds or lies in the input")
    _refused(capsys, _ingest(small_tree, small_tree.parent), "is, holds or lies in the input")
    assert sorted(p.name for p in small_tree.iterdir()) == before
    _refused(capsys, _ingest(small_tree, "."), "not an output")  # the repository itself


def test_out_refuses_an_existing_file_and_an_unwritable_place(small_tree, tmp_path, capsys):
    f = tmp_path / "report.txt"
    f.write_text("precious")
    _refused(capsys, _ingest(small_tree, f), "is an existing file")
    assert f.read_text() == "precious" and not list(tmp_path.glob(".report.txt.old-*"))
    _refused(capsys, _ingest(small_tree, f / "sub"), "cannot write in")


def test_a_previous_output_of_the_same_stage_is_replaced(small_tree, tmp_path, capsys):
    out = tmp_path / "ingested"
    assert main(_ingest(small_tree, out)) == 0
    assert json.loads((out / MANIFEST).read_text()) == {"stage": "ingest"}
    assert main(_ingest(small_tree, out)) == 0  # rerun: same stage, replaced
    capsys.readouterr()
    # An output of another stage is not.
    (out / MANIFEST).write_text(json.dumps({"stage": "train"}))
    _refused(capsys, _ingest(small_tree, out), "is an output of `hlp train`")


def test_an_out_in_a_folder_that_does_not_exist_yet_is_made(small_tree, tmp_path):
    """A fresh clone has no data/: `--out data/ingested` must work (it did not)."""
    out = tmp_path / "data" / "ingested"
    assert main(_ingest(small_tree, out)) == 0
    assert (out / MANIFEST).exists() and not list(out.parent.glob(".*.lock"))


def test_a_second_run_on_the_same_out_stops_with_one_line(small_tree, tmp_path, capsys):
    out = tmp_path / "ingested"
    with open(tmp_path / ".ingested.lock", "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running `hlp` holds it
        _refused(capsys, _ingest(small_tree, out), "another `hlp` run is writing it")
    assert not out.exists()


def test_leftovers_of_killed_runs_are_swept(small_tree, tmp_path):
    dead = 2**22 + 12345  # beyond pid_max: no such process
    stale = tmp_path / f".ingested.tmp-{dead}"
    stale.mkdir()
    (stale / "trials.parquet").write_text("half written")
    mine = tmp_path / f".ingested.tmp-{os.getpid()}x"  # not a leftover's name: untouched
    mine.mkdir()
    assert main(_ingest(small_tree, tmp_path / "ingested")) == 0
    assert not stale.exists() and mine.exists()


def _stage(small_tree, out) -> subprocess.Popen:
    env = {**os.environ, "CI": "true"}
    cmd = [sys.executable, "-m", "pipeline.cli", *_ingest(small_tree, out, "--workers", "2")]
    return subprocess.Popen(cmd, cwd=REPO, env=env, stderr=subprocess.PIPE, text=True)


def _workers_of(proc: subprocess.Popen, timeout: float = 20.0) -> list[psutil.Process]:
    """The pool's worker processes of a running stage, once they exist."""
    parent, t0 = psutil.Process(proc.pid), time.monotonic()
    while time.monotonic() - t0 < timeout:
        kids = [k for k in parent.children(recursive=True) if "spawn_main" in " ".join(k.cmdline())]
        if len(kids) >= 2:
            return kids
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    pytest.skip("the stage finished before its workers could be seen")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_killed_stage_leaves_no_workers_and_no_output(sample_zip, tmp_path, sig):
    out = tmp_path / "ingested"
    proc = _stage(sample_zip, out)
    workers = _workers_of(proc)
    proc.send_signal(sig)
    proc.wait(timeout=30)
    _, alive = psutil.wait_procs(workers, timeout=10)
    assert not alive, [p.cmdline() for p in alive]
    if sig == signal.SIGTERM:
        assert proc.returncode == 128 + signal.SIGTERM
        assert "terminated" in proc.stderr.read()
    assert not out.exists()  # nothing that looks complete
    assert main(_ingest(sample_zip, out)) == 0  # and the next run goes through
