"""No setting ignored, no traceback on interrupts, limits and pipes, harmless formatting read:
each fault ends in one line naming what is wrong, and nothing is lost."""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from pipeline.cli import main
from pipeline.deploy import cache
from pipeline.ingest.run import run as ingest
from pipeline.params import IngestParams

REPO = Path(__file__).resolve().parents[1]
MOVE = "sub_01/T011/movement"


def _one_line(capsys, args, status=2, *words) -> str:
    assert main(args) == status, args
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    for w in words:
        assert w in err, err
    return err


# ---- settings --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, command, words",
    [
        ("", "segment", ("params file is empty",)),
        ("trian:\n  folds: 3\n", "segment", ("unknown section(s) ['trian']",)),
        ("train:\n  folds: 3\n  seed: 2\n  folds: 4\n", "segment", (":4:", "'folds' given twice")),
        ("train:\n  folds: 3\ntrain:\n  seed: 2\n", "segment", (":3:", "'train' given twice")),
        ("train:\n  folds: [3\n", "segment", (":3:", "not valid YAML")),
        ("train: [1, 2]\n", "segment", ("section 'train' must be a mapping",)),
        ("segment:\n  modes: []\n", "segment", ("modes", "at least 1 item")),
        ("select:\n  modes: []\n", "select", ("modes", "at least 1 item")),
        ("select:\n  alphas: []\n", "select", ("alphas", "at least 1 item")),
    ],
)  # fmt: skip
def test_no_setting_is_ignored(tmp_path, capsys, text, command, words):
    params = tmp_path / "params.yaml"
    params.write_text(text)
    folders = {}
    for stage in ("ingest", "segment", "train"):  # inputs that pass the input checks
        folders[stage] = tmp_path / stage
        folders[stage].mkdir()
        (folders[stage] / ".hlp-output.json").write_text(json.dumps({"stage": stage}))
    inputs = {
        "segment": ["--in", str(folders["ingest"])],
        "select": ["--ingest", str(folders["ingest"]), "--segmented", str(folders["segment"]),
                   "--models", str(folders["train"])],
    }[command]  # fmt: skip
    args = [command, *inputs, "--out", str(tmp_path / "out"), "--params", str(params)]
    err = _one_line(capsys, args, 2, *words)
    assert str(params) in err and not (tmp_path / "out").exists()


def test_a_scene_file_with_a_key_twice_is_refused(tmp_path, capsys, sample_models):
    scene = tmp_path / "scene.json"
    scene.write_text('{\n "obstacles": [],\n "target": {"x": 0.1, "z": 0.2, "x": 0.3},\n'
                     ' "start": {"x": 0.0, "z": -0.25}\n}\n')  # fmt: skip
    models = sample_models / "reference" / "fold_0"
    _one_line(
        capsys, ["plan", str(scene), "--models", str(models)], 2, ":3:", "key 'x' given twice"
    )


# ---- inputs people really have ---------------------------------------------------------------


def test_harmless_formatting_is_read(small_tree, tmp_path):
    """Blank lines at the end and between rows, a byte-order mark and CRLF endings: the
    trial is ingested with exactly the frames of the clean copy."""
    clean = ingest(IngestParams(workers=1), small_tree, tmp_path / "clean", quiet=True)
    hand = small_tree / MOVE / "HandTracker_movement_T011.csv"
    lines = hand.read_text().splitlines()
    hand.write_bytes(
        ("\ufeff" + "\r\n".join([*lines[:40], "", *lines[40:]]) + "\r\n\n \n").encode()
    )
    log = small_tree / MOVE / "interaction_log_T011.csv"
    log.write_text(log.read_text() + "\n\n")
    report = ingest(IngestParams(workers=1), small_tree, tmp_path / "messy", quiet=True)
    assert report["trials_quarantined"] == 0 and report["frames_written"] == clean["frames_written"]
    a = pq.read_table(tmp_path / "clean" / "frames")
    b = pq.read_table(tmp_path / "messy" / "frames")
    assert a.sort_by([("trial", "ascending"), ("frame", "ascending")]).equals(
        b.sort_by([("trial", "ascending"), ("frame", "ascending")])
    )


def test_quarantine_reasons_print_plain_numbers(small_tree, tmp_path):
    path = small_tree / MOVE / "HandTracker_movement_T011.csv"
    lines = path.read_text().splitlines()
    fields = lines[50].split(",")
    fields[0] = "0.5"
    lines[50] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    ingest(IngestParams(workers=1), small_tree, tmp_path / "out", quiet=True)
    rows = pq.read_table(tmp_path / "out" / "trials.parquet").to_pylist()
    (reason,) = [r["reason"] for r in rows if r["status"] != "ok"]
    assert "time 0.5 does not increase" in reason and "np." not in reason, reason


# ---- interrupts, limits, pipes ---------------------------------------------------------------


def _default_sigint() -> None:
    """A child that reacts to Ctrl-C even when this suite runs in the background (where
    the shell starts it with SIGINT ignored, and a child inherits that)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _hlp(*args, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "pipeline.cli", *args],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group, as a terminal's foreground job
        preexec_fn=_default_sigint,
        **kwargs,
    )


def _descendants_of_session(sid: int) -> list[int]:
    alive = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                if os.getsid(int(proc.name)) == sid:
                    alive.append(int(proc.name))
            except (ProcessLookupError, PermissionError):
                pass
    return alive


def test_ctrl_c_during_train_is_one_line_and_leaves_no_process(sample_segment, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("train:\n  train_participants: 4\n  folds: 5\n  workers: 2\n")
    job = _hlp("train", "--in", str(sample_segment), "--out", str(tmp_path / "models"),
               "--params", str(params), "--quiet")  # fmt: skip
    deadline = time.monotonic() + 60
    while len(_descendants_of_session(job.pid)) < 3 and time.monotonic() < deadline:
        time.sleep(0.2)  # until the two workers are up
    time.sleep(2)  # and fitting
    assert job.poll() is None
    os.killpg(job.pid, signal.SIGINT)  # what Ctrl-C sends: the whole foreground group
    _, err = job.communicate(timeout=60)
    assert job.returncode == 130, err
    assert err.decode().strip() == "hlp train: interrupted"
    deadline = time.monotonic() + 10  # stopped workers may take a moment to be reaped
    while _descendants_of_session(job.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = {p: Path(f"/proc/{p}/cmdline").read_bytes() for p in _descendants_of_session(job.pid)}
    assert left == {}
    assert not (tmp_path / "models").exists()


@pytest.mark.parametrize("delay", [0.4, 0.9, 1.2, 1.6])
def test_ctrl_c_early_in_train_is_one_line(sample_segment, tmp_path, delay):
    """Ctrl-C while the stage imports its libraries or starts its workers (the moments when
    an interrupt breaks an import, or reaches a worker before it ignores it)."""
    params = tmp_path / "params.yaml"
    params.write_text("train:\n  train_participants: 4\n  folds: 5\n  workers: 2\n")
    job = _hlp("train", "--in", str(sample_segment), "--out", str(tmp_path / "models"),
               "--params", str(params), "--quiet")  # fmt: skip
    time.sleep(delay)
    os.killpg(job.pid, signal.SIGINT)
    _, err = job.communicate(timeout=60)
    assert (job.returncode, err.decode().strip()) == (130, "hlp train: interrupted")


def test_a_closed_stdout_ends_quietly(sample_models, tmp_path):
    scene = tmp_path / "scene.json"
    obstacles = [
        {"name": "Med", "x": 0.2, "z": -0.105, "width": 0.10, "depth": 0.05},
        {"name": "Long", "x": -0.06, "z": 0.055, "width": 0.15, "depth": 0.05},
    ]
    scene.write_text(
        json.dumps(
            {
                "obstacles": obstacles,
                "target": {"x": 0.0, "z": 0.175},
                "start": {"x": 0.0, "z": -0.25},
                "rows": [-0.105, 0.055],
            }
        )
    )
    read, write = os.pipe()
    os.close(read)  # the reader has gone, as after `| head`
    done = subprocess.run(
        [sys.executable, "-m", "pipeline.cli", "plan", str(scene), "--models",
         str(sample_models / "reference" / "fold_0")],
        cwd=REPO, stdout=write, stderr=subprocess.PIPE,
    )  # fmt: skip
    os.close(write)
    assert done.returncode == 141 and done.stderr == b"", done.stderr.decode()


def test_a_file_size_limit_is_one_line_and_keeps_the_previous_output(small_tree, tmp_path):
    out = tmp_path / "out"
    ingest(IngestParams(workers=1), small_tree, out, quiet=True)
    before = sorted(p.relative_to(out) for p in out.rglob("*"))
    largest = max(p.stat().st_size for p in out.rglob("*") if p.is_file())

    def limit():  # below the largest output file, so writing it must fail
        resource.setrlimit(resource.RLIMIT_FSIZE, (largest // 2, largest // 2))

    done = subprocess.run(
        [sys.executable, "-m", "pipeline.cli", "ingest", "--source", str(small_tree),
         "--out", str(out), "--quiet", "--workers", "1"],
        cwd=REPO, capture_output=True, preexec_fn=limit,
    )  # fmt: skip
    err = done.stderr.decode()
    assert done.returncode == 1 and err.count("\n") == 1, err
    assert "file too large" in err and "previous output is intact" in err
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == before


def test_out_through_a_symlink_writes_behind_the_link(small_tree, tmp_path):
    target = tmp_path / "real"
    link = tmp_path / "link"
    link.symlink_to(target, target_is_directory=True)
    assert main(["ingest", "--source", str(small_tree), "--out", str(link), "--quiet"]) == 0
    assert link.is_symlink() and (target / "trials.parquet").exists()
    assert main(["ingest", "--source", str(small_tree), "--out", str(link), "--quiet"]) == 0
    assert link.is_symlink() and (target / "trials.parquet").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real", "src"]


def test_a_damaged_cache_record_is_redone_with_a_warning(tmp_path, capsys):
    store = cache.ResultCache(tmp_path)
    store.put("k", {"row": {}, "points": []})  # not the shape a run writes
    path = tmp_path / "k.json"
    assert store.get("k") is None
    assert "damaged" in capsys.readouterr().err and not path.exists()
    path.write_text('{"row": ')
    assert store.get("k") is None
    assert str(path) in capsys.readouterr().err
    store.put("k2", {"row": None})  # a check with nothing to run: kept
    assert store.get("k2") == {"key": "k2", "row": None}
    (tmp_path / "k3.json").write_bytes((tmp_path / "k2.json").read_bytes())  # another's record
    assert store.get("k3") is None and "is the record of key 'k2'" in capsys.readouterr().err


def test_deploy_workers_leave_no_temporary_folder(sample_models):
    from pipeline.deploy import tasks
    from pipeline.deploy.run import _models

    before = set(Path(tempfile.gettempdir()).glob("hlp-models-*"))
    blob = _models(sample_models / "corrected" / "fold_0", "corrected", 0)
    tasks._MODELS.clear()
    tasks._models(blob["files"], blob["fingerprint"], "corrected")
    assert set(Path(tempfile.gettempdir()).glob("hlp-models-*")) == before


def test_ctrl_c_during_a_ray_sweep_leaves_no_process(tmp_path):
    """The deploy sweep's backend: Ctrl-C stops the driver, and Ray's processes with it."""
    script = (
        "import sys, time\n"
        "from pipeline import parallel\n"
        "def nap(seconds):\n"
        "    time.sleep(seconds)\n"
        "try:\n"
        "    list(parallel.run_tasks(nap, [(60,), (60,)], workers=2, backend='ray',"
        " quiet=True))\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', file=sys.stderr)\n"
        "    sys.exit(130)\n"
    )
    job = subprocess.Popen([sys.executable, "-c", script], cwd=REPO, stderr=subprocess.PIPE,
                           start_new_session=True, preexec_fn=_default_sigint)  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # until Ray's workers run the tasks
        names = [Path(f"/proc/{p}/cmdline").read_bytes() for p in _descendants_of_session(job.pid)]
        if sum(b"ray::nap" in n for n in names) == 2:
            break
        time.sleep(0.5)
    os.killpg(job.pid, signal.SIGINT)
    _, err = job.communicate(timeout=60)
    assert job.returncode == 130 and err.decode().strip().endswith("interrupted"), err
    deadline = time.monotonic() + 15
    while _descendants_of_session(job.pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _descendants_of_session(job.pid) == []
