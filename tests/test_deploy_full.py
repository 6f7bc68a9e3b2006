"""The committed full robot sweep: its report is a pure function of its committed records,
and the records are the runs its pre-registered design asked for."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pipeline.cli import main
from pipeline.deploy.run import read_records

FULL = Path(__file__).resolve().parents[1] / "reports" / "full"
REPORTS = ("robot.md", "robot.json", "robot_metrics.json", "robot_anytime.csv")


def test_the_committed_report_is_rewritten_from_its_records(tmp_path):
    records = FULL / "runs.parquet"
    assert (
        main(["deploy", "--report-only", "--records", str(records), "--reports", str(tmp_path)])
        == 0
    )
    for name in REPORTS:
        assert (tmp_path / name).read_bytes() == (FULL / name).read_bytes(), name


def test_the_sweep_ran_its_design():
    table, meta = read_records(FULL / "runs.parquet")
    design = json.loads((FULL / "design.json").read_text())
    params = meta["params"]
    for key in ("scenes", "seeds", "seed", "mode", "fold", "methods"):
        assert params[key] == design[key], key
    # Committed one condition at a time, in the design's order: the first k of them.
    conditions = list(params["conditions"])
    assert conditions == design["conditions"][: len(conditions)], conditions
    assert params["speed_fraction"] == design["speed_fraction"]
    assert params["power_scenes"] == design["power_scenes"]
    assert params["optimiser"] == design["optimiser"]
    df = table.to_pandas()
    sweep = df[df["check"].isna()]
    n, seeds = design["scenes"], design["seeds"]
    assert set(sweep["condition"]) == set(conditions)
    for condition in conditions:
        rows = sweep[sweep["condition"] == condition]
        for method in ("hlp", "sto", "corridor"):
            runs = rows[rows["method"] == method]
            assert len(runs) == n * seeds and set(runs["scene"]) == set(range(n)), method
            assert sorted(set(runs["seed"])) == list(range(seeds))
        assert len(rows[rows["method"] == "line"]) == n
    # Every verdict is the kept sequence's executed again: its history's last entry (the
    # rollout's) says the same, but for runs the report counts as clean in the rollout and
    # not on replay (never the other way round).
    last = (np.array([f[-1] for f in df["history_flags"]]) & 4) > 0
    clean = df["clean_success"].to_numpy()
    assert not (clean & ~last).any()
    robot = json.loads((FULL / "robot.json").read_text())
    replayed = sum(r["replay_not_clean_runs"] for t in robot["table"].values() for r in t.values())
    sweep_last = last[df["check"].isna().to_numpy()]
    assert replayed == int((sweep_last & ~clean[df["check"].isna().to_numpy()]).sum())
    assert (df["steps"] == [s[-1] for s in df["history_steps"]]).all()
