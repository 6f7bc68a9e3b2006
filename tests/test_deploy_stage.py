"""`hlp deploy` end to end on a few scenes: results, reports, recording, the results cache
(resume and reuse), and the Ray task runner."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from pipeline import parallel, rerun_io, schemas
from pipeline.cli import main
from pipeline.deploy import cache, report, run


def _deploy(tmp_path, models, *extra, scenes=1, workers=0):
    (tmp_path / "params.yaml").write_text(
        "deploy:\n  mode: reference\n  rerun_scenes: 1\n  power_scenes: 3\n  seeds: 2\n"
        f"  scenes: {scenes}\n  workers: {workers}\n"
        "  optimiser:\n    samples: 4\n    iterations: 3\n    budget_steps: 20000\n"
    )
    return main(
        [
            "deploy",
            "--models",
            str(models),
            "--out",
            str(tmp_path / "deployed"),
            "--reports",
            str(tmp_path / "reports"),
            "--cache",
            str(tmp_path / "cache"),
            "--params",
            str(tmp_path / "params.yaml"),
            "--conditions",
            "generalisation_1",
            "generalisation_2_9",
            "--quiet",
            *extra,
        ]
    )


def test_deploy_writes_records_reports_and_recording(sample_models, tmp_path):
    records = tmp_path / "runs.parquet"
    assert _deploy(tmp_path, sample_models, "--rrd", str(tmp_path / "deploy.rrd"),
                   "--records", str(records)) == 0  # fmt: skip
    table = pq.read_table(tmp_path / "deployed" / "runs.parquet")
    schemas.validate(table, schemas.DEPLOY_RUNS, "runs")
    assert pq.read_table(records).equals(table)
    df = table.to_pandas()
    sweep, checks = df[df["check"].isna()], df[df["check"].notna()]
    # 2 conditions x 1 scene: 3 optimised methods x 2 seeds, and the line once.
    assert len(sweep) == 2 * (3 * 2 + 1)
    assert set(sweep["method"]) == {"hlp", "sto", "corridor", "line"}
    assert (sweep[sweep["method"] == "line"]["seed"] == 0).all()
    assert set(checks["check"]) <= {"immovable_line", "free_corridor"} and len(checks) >= 3
    assert (df["iterations"] <= 3).all() and (df["stop"] != "wall_cap").all()
    assert (df["steps"] <= 20_000).all()  # the budget holds
    assert (~df["clean_success"] | df["strict_success"]).all()  # clean implies strict
    assert (~df["strict_success"] | df["success"]).all()  # strict implies the paper's
    assert (df["steps_to_clean"].notna() >= df["clean_success"]).all()
    for row in df.itertuples():
        assert row.steps == row.history_steps[-1] and len(row.history_flags) == row.iterations + 1
        assert bool(row.history_flags[-1] & 4) == row.clean_success  # the kept verdict
    optimised = sweep[sweep["method"] != "line"]
    assert (optimised["opt_cpu_s"] > 0).all()
    robot = json.loads((tmp_path / "reports" / "robot.json").read_text())
    for condition in ("generalisation_1", "generalisation_2_9"):
        for method in ("hlp", "sto", "corridor", "line"):
            r = robot["table"][condition][method]
            rows = sweep[(sweep.condition == condition) & (sweep.method == method)]
            assert r["scenes"] == 1 and r["runs"] == len(rows)
            assert r["clean_success_runs"] == int(rows["clean_success"].sum())
            assert r["success_rate"] == pytest.approx(float(rows["success"].mean()))
    assert set(robot["power"]) == {"line_floor", "immovable_line", "free_corridor", "detection"}
    assert robot["run"] == "smoke" and {"mujoco", "dm-control", "numpy"} <= set(robot["versions"])
    assert set(robot["comparison"]["generalisation_1"]) == {"sto", "corridor"}
    assert robot["power"]["detection"]["holds"]
    curves = (tmp_path / "reports" / "robot_anytime.csv").read_text().splitlines()
    assert curves[0] == "condition,method,iterations,share" and len(curves) == 1 + 8 * (3 + 1)
    md = (tmp_path / "reports" / "robot.md").read_text()
    assert "clean success" in md and "Holm" in md and "| Gen I | HLP |" in md
    assert "A smoke run that decides nothing" in md
    assert (tmp_path / "reports" / "robot_success.png").stat().st_size > 10_000
    entities = rerun_io.summarize(tmp_path / "deploy.rrd")
    # The robot's own geometry: its links' and fingers' bodies, each moving by its pose.
    assert any(e.endswith("gen1_000_hlp/robot/jaco_arm_b_3") for e in entities)
    assert any(
        e.endswith("gen1_000_hlp/robot/jaco_arm_jaco_hand_b_finger_tip_2/geom_0") for e in entities
    )
    assert any(e.endswith("gen2_9_000_line/objects/target") for e in entities)
    assert any(e.endswith("gen1_000_corridor/events") for e in entities)  # contacts and verdict
    assert len(json.loads((tmp_path / "deployed" / "scenes.json").read_text())) == 2
    # The reports again from the records alone: the same bytes.
    again = tmp_path / "again"
    assert (
        main(["deploy", "--report-only", "--records", str(records), "--reports", str(again)]) == 0
    )
    for name in ("robot.json", "robot.md", "robot_metrics.json", "robot_anytime.csv"):
        assert (again / name).read_bytes() == (tmp_path / "reports" / name).read_bytes(), name


def test_a_rerun_without_the_cache_writes_the_same_reports(sample_models, tmp_path):
    """What a fresh clone's `dvc repro` does: the same runs simulated again (other CPU
    seconds) leave every tracked report byte for byte as it was."""
    first, second = tmp_path / "first", tmp_path / "second"
    for folder in (first, second):
        folder.mkdir()
        assert _deploy(folder, sample_models) == 0
    for name in ("robot.json", "robot.md", "robot_metrics.json", "robot_anytime.csv"):
        assert (first / "reports" / name).read_bytes() == (second / "reports" / name).read_bytes()
    runs = [pq.read_table(f / "deployed" / "runs.parquet").to_pandas() for f in (first, second)]
    assert not runs[0]["opt_cpu_s"].equals(runs[1]["opt_cpu_s"])  # it did run twice


def test_a_larger_sweep_reuses_the_finished_runs(sample_models, tmp_path, capsys):
    assert _deploy(tmp_path, sample_models) == 0
    first = pq.read_table(tmp_path / "deployed" / "runs.parquet").to_pandas()
    records = sorted((tmp_path / "cache").glob("*.json"))
    assert len(records) >= len(first)  # a corridor check with no corridor is a record too
    # A killed run leaves a partial record and a temporary file; a record copied into
    # another run's place is caught by its own key: each is run again.
    records[0].write_text("{not json")
    records[2].write_bytes(records[1].read_bytes())
    (tmp_path / "cache" / ".stale.123.tmp").write_text("x")
    capsys.readouterr()
    assert _deploy(tmp_path, sample_models, scenes=2) == 0
    err = capsys.readouterr().err
    assert f"{len(records) - 2} from the cache" in err, err  # the damaged two run again
    assert "is the record of key" in err
    second = pq.read_table(tmp_path / "deployed" / "runs.parquet").to_pandas()
    assert not (tmp_path / "cache" / ".stale.123.tmp").exists()
    keep = ["condition", "scene", "method", "seed", "check", "clean_success", "cost_final"]
    merged = first[keep].merge(
        second[keep], on=["condition", "scene", "method", "seed", "check"], suffixes=("", "_2")
    )
    assert len(merged) == len(first)
    assert (merged["clean_success"] == merged["clean_success_2"]).all()
    assert np.allclose(merged["cost_final"], merged["cost_final_2"])  # deterministic


def test_the_cache_key_changes_with_what_a_result_depends_on():
    scene = {"name": "s", "obstacles": []}
    seed = [7, 1, 0, 1, 0]

    def key(scene=scene, method="sto", settings=None, models=None, code="code", seed=seed):
        return cache.key(scene, method, settings or {"samples": 16}, models, code, seed)

    k = key()
    assert k == key(scene=dict(scene))
    assert k != key(method="hlp")
    assert k != key(settings={"samples": 8})
    assert k != key(models="models")
    assert k != key(code="code2")
    assert k != key(scene={**scene, "name": "t"})
    assert k != key(seed=[7, 1, 1, 1, 0])


def test_a_runs_seed_does_not_depend_on_the_sweeps_size():
    """Scene 1 of Generalisation II-5 draws the same noise in a 6-scene and a 100-scene
    sweep (it was once its position in the whole sweep's list), and each seed index its own."""
    seed = run.task_seed(7, "generalisation_2_5", 1, "sto", 0)
    assert seed == (7, 1, 1, 1, 0) and run.task_seed(7, "generalisation_2_5", 1, "hlp", 0) != seed
    assert run.task_seed(7, "generalisation_2_5", 1, "sto", 1) != seed


def test_run_tasks_on_local_ray_yields_every_result():
    # A function the workers can import (a test module's own is not on their path).
    jobs = [((k, k * k),) for k in range(6)]
    compact = {"separators": (",", ":")}
    run = parallel.run_tasks(json.dumps, jobs, workers=2, backend="ray", quiet=True, shared=compact)
    assert dict(run) == {j: f"[{j[0][0]},{j[0][1]}]" for j in jobs}
    for backend in ("ray", "process"):
        local = dict(parallel.run_tasks(json.dumps, jobs, workers=0, backend=backend, quiet=True))
        assert local == {j: f"[{j[0][0]}, {j[0][1]}]" for j in jobs}
    pooled = dict(parallel.run_tasks(json.dumps, jobs, workers=2, quiet=True, shared=compact))
    assert pooled == {j: f"[{j[0][0]},{j[0][1]}]" for j in jobs}


@pytest.mark.parametrize(("k", "n", "expected"), [(0, 10, (0.0, 0.278)), (5, 10, (0.237, 0.763))])
def test_wilson_interval(k, n, expected):
    lo, hi = report.wilson(k, n)
    assert lo == pytest.approx(expected[0], abs=1e-3) and hi == pytest.approx(expected[1], abs=1e-3)
