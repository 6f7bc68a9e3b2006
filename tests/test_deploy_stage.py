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
        "deploy:\n  budget_steps: 10000\n  samples: 4\n  mode: reference\n  rerun_scenes: 1\n"
        f"  power_scenes: 3\n  scenes: {scenes}\n  workers: {workers}\n"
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


def test_deploy_writes_results_reports_and_recording(sample_models, tmp_path):
    assert _deploy(tmp_path, sample_models, "--rrd", str(tmp_path / "deploy.rrd")) == 0
    table = pq.read_table(tmp_path / "deployed" / "results.parquet")
    schemas.validate(table, schemas.DEPLOY_RESULTS, "results")
    df = table.to_pandas()
    assert len(df) == 6 and set(df["method"]) == {"hlp", "sto", "line"}
    assert np.allclose(df["total_s"], df["init_s"] + df["opt_s"])
    assert (df[df["method"] == "line"]["iterations"] == 0).all()
    assert (df["steps"] <= 10_000).all() and not df["capped"].any()  # the budget holds
    solved = df["strict_success"]
    assert (df["steps_to_strict"].notna() == solved).all()
    assert (df[df["method"] != "line"]["opt_cpu_s"] > 0).all()
    assert (~df["strict_success"] | df["success"]).all()  # strict implies the paper's
    robot = json.loads((tmp_path / "reports" / "robot.json").read_text())
    for condition in ("generalisation_1", "generalisation_2_9"):
        for method in ("hlp", "sto", "line"):
            r = robot["table"][condition][method]
            rows = df[(df.condition == condition) & (df.method == method)]
            assert r["scenes"] == 1
            assert r["strict_successes"] == int(rows["strict_success"].sum())
            assert r["success_rate"] == float(rows["success"].mean())
            lo, hi = r["strict_success_ci"]
            assert 0 <= lo <= r["strict_success_rate"] <= hi <= 1
    assert set(robot["power"]) == {"line_floor", "immovable_line", "free_corridor", "detection"}
    assert robot["run"] == "smoke" and {"mujoco", "dm-control", "numpy"} <= set(robot["versions"])
    assert robot["comparison"]["generalisation_1"]["verdict"]["strict_success"] is None
    curves = (tmp_path / "reports" / "robot_anytime.csv").read_text().splitlines()
    assert curves[0] == "condition,method,budget_ksteps,share" and len(curves) == 1 + 6 * 121
    assert robot["power"]["detection"]["holds"]
    md = (tmp_path / "reports" / "robot.md").read_text()
    assert "strict success" in md and "McNemar" in md and "| generalisation_1 | HLP |" in md
    assert "A smoke run that decides nothing" in md
    assert (tmp_path / "reports" / "robot_success.png").stat().st_size > 10_000
    entities = rerun_io.summarize(tmp_path / "deploy.rrd")
    # The robot's own geometry: its links' and fingers' bodies, each moving by its pose.
    assert any(e.endswith("gen1_000_hlp/robot/jaco_arm_b_3") for e in entities)
    assert any(
        e.endswith("gen1_000_hlp/robot/jaco_arm_jaco_hand_b_finger_tip_2/geom_0") for e in entities
    )
    assert any(e.endswith("gen2_9_000_line/objects/target") for e in entities)
    assert any(e.endswith("gen1_000_sto/events") for e in entities)  # contacts and verdict
    assert len(json.loads((tmp_path / "deployed" / "scenes.json").read_text())) == 2


def test_a_larger_sweep_reuses_the_finished_runs(sample_models, tmp_path, capsys):
    assert _deploy(tmp_path, sample_models) == 0
    first = pq.read_table(tmp_path / "deployed" / "results.parquet").to_pandas()
    records = sorted((tmp_path / "cache").glob("*.json"))
    assert len(records) == 6
    # A killed run leaves a partial record and a temporary file: both are handled.
    records[0].write_text("{not json")
    (tmp_path / "cache" / ".stale.123.tmp").write_text("x")
    capsys.readouterr()
    assert _deploy(tmp_path, sample_models, scenes=2) == 0
    err = capsys.readouterr().err
    assert "7 runs, 5 from the cache" in err, err  # the corrupt record is run again
    second = pq.read_table(tmp_path / "deployed" / "results.parquet").to_pandas()
    assert len(second) == 12 and not (tmp_path / "cache" / ".stale.123.tmp").exists()
    keep = ["scene", "method", "strict_success", "iterations", "cost_final"]
    merged = first[keep].merge(second[keep], on=["scene", "method"], suffixes=("", "_again"))
    assert len(merged) == 6
    assert (merged["strict_success"] == merged["strict_success_again"]).all()
    assert np.allclose(merged["cost_final"], merged["cost_final_again"])  # deterministic


def test_the_cache_key_changes_with_what_a_result_depends_on():
    scene = {"name": "s", "obstacles": []}
    seed = [7, 1, 0, 1]

    def key(scene=scene, method="sto", settings=None, models=None, code="code", seed=seed):
        return cache.key(scene, method, settings or {"samples": 16}, models, code, seed)

    k = key()
    assert k == key(scene=dict(scene))
    assert k != key(method="hlp")
    assert k != key(settings={"samples": 8})
    assert k != key(models="models")
    assert k != key(code="code2")
    assert k != key(scene={**scene, "name": "t"})
    assert k != key(seed=[7, 1, 1, 1])


def test_a_runs_seed_does_not_depend_on_the_sweeps_size():
    """Scene 1 of Generalisation II-5 draws the same noise in a 6-scene and a 100-scene
    sweep (it was once its position in the whole sweep's list)."""
    seed = run.task_seed(7, "generalisation_2_5", 1, "sto")
    assert seed == (7, 1, 1, 1) and run.task_seed(7, "generalisation_2_5", 1, "hlp") != seed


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
