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
    for key in ("conditions", "scenes", "seeds", "seed", "mode", "fold", "methods"):
        assert params[key] == design[key], key
    assert params["speed_fraction"] == design["speed_fraction"]
    assert params["power_scenes"] == design["power_scenes"]
    assert params["optimiser"] == design["optimiser"]
    df = table.to_pandas()
    sweep = df[df["check"].isna()]
    n, seeds = design["scenes"], design["seeds"]
    for condition in design["conditions"]:
        rows = sweep[sweep["condition"] == condition]
        for method in ("hlp", "sto", "corridor"):
            runs = rows[rows["method"] == method]
            assert len(runs) == n * seeds and set(runs["scene"]) == set(range(n)), method
            assert sorted(set(runs["seed"])) == list(range(seeds))
        assert len(rows[rows["method"] == "line"]) == n
    # Every verdict is the kept sequence's, as its history's last entry says.
    last = np.array([f[-1] for f in df["history_flags"]])
    assert np.array_equal((last & 4) > 0, df["clean_success"].to_numpy())
    assert (df["steps"] == [s[-1] for s in df["history_steps"]]).all()
