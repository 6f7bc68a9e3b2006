"""The robot sweep's paired statistics and decision rule on cases with known answers, and the
report built from records alone."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from pipeline.deploy import markdown, report, stats
from pipeline.deploy.outcome import CLEAN, STRICT, SUCCESS
from pipeline.params import OptimiserParams


def test_holm_adjusts_in_order_and_keeps_untested_claims():
    adjusted = stats.holm({"a": 0.01, "b": 0.04, "c": 0.03, "d": None})
    assert adjusted == pytest.approx({"a": 0.03, "b": 0.06, "c": 0.06, "d": None})


def test_paired_shares_match_the_t_tests():
    rng = np.random.default_rng(1)
    a, b = rng.uniform(size=40), rng.uniform(size=40)
    r = stats.paired_shares(a, b)
    d = a - b
    assert r["difference"] == pytest.approx(d.mean())
    assert r["p_superiority"] == pytest.approx(sps.ttest_rel(a, b).pvalue)
    lower = sps.ttest_1samp(d, -stats.MARGIN, alternative="greater").pvalue
    upper = sps.ttest_1samp(d, stats.MARGIN, alternative="less").pvalue
    assert r["p_equivalence"] == pytest.approx(max(lower, upper))
    assert r["a_ahead"] + r["b_ahead"] + r["tied"] == 40


def test_identical_methods_are_equivalent_only_on_enough_scenes():
    shares = np.repeat([0.0, 1 / 3, 2 / 3, 1.0], 15)
    r = stats.paired_shares(shares, shares)
    assert r["p_superiority"] == 1.0  # d = 0 on every scene: the exact bound 0.9^n
    assert r["p_equivalence"] == pytest.approx(0.9**60)
    assert stats.decide(r["p_superiority"], r["p_equivalence"], r["difference"], "hlp", "sto") == (
        "equivalent"
    )
    few = stats.paired_shares(shares[:3], shares[:3])
    assert few["p_equivalence"] == pytest.approx(0.729)  # three tied scenes show nothing
    assert stats.decide(few["p_superiority"], few["p_equivalence"], 0.0, "hlp", "sto") is None
    always = stats.paired_shares(np.ones(8), np.zeros(8))
    assert always["p_superiority"] == pytest.approx(2 * 0.5**8)  # the sign test


def test_a_clear_lead_is_decided_and_noise_is_not():
    rng = np.random.default_rng(2)
    a = (rng.uniform(size=(60, 3)) < 0.8).mean(axis=1)
    b = (rng.uniform(size=(60, 3)) < 0.3).mean(axis=1)
    r = stats.paired_shares(a, b)
    assert stats.decide(r["p_superiority"], r["p_equivalence"], r["difference"], "a", "b") == "a"
    assert stats.decide(r["p_superiority"], r["p_equivalence"], -r["difference"], "a", "b") == "b"
    noise = stats.paired_shares(a[:6], a[::-1][:6])
    assert stats.decide(noise["p_superiority"], noise["p_equivalence"], 0.05, "a", "b") is None


def test_the_log_ratio_is_a_geometric_mean():
    b = np.array([10.0, 20.0, 40.0, 80.0])
    r = stats.log_ratio(b / 5, b)
    assert r["ratio"] == pytest.approx(0.2) and r["ci"] == pytest.approx([0.2, 0.2])
    assert r["p"] == 0.0  # the same ratio on every scene
    assert stats.log_ratio(np.array([1.0, 4.0]), np.array([1.0, 1.0]))["ratio"] == pytest.approx(2)


def test_the_ratio_of_means_pools_runs_over_scenes():
    a = [np.array([1.0, 3.0]), np.array([]), np.array([2.0])]
    b = [np.array([10.0]), np.array([20.0, 30.0]), np.array([])]
    r = stats.ratio_of_means(a, b, bound=0.2)
    assert r["ratio"] == pytest.approx(2.0 / 20.0) and (r["runs_a"], r["runs_b"]) == (3, 3)
    assert r["ci"][0] <= r["ratio"] <= r["ci"][1]


def test_anytime_reads_the_kept_sequence_after_each_iteration():
    df = pd.DataFrame(
        {
            "condition": "c",
            "method": "m",
            "history_flags": [[0, CLEAN, CLEAN], [0, STRICT], [SUCCESS | STRICT | CLEAN]],
        }
    )
    curve = report.anytime(df, 3)
    assert [x["share"] for x in curve] == pytest.approx([1 / 3, 2 / 3, 2 / 3, 2 / 3], abs=1e-4)
    assert report.last_quarter(curve, 3) == {"c": {"m": 0.0}}


def _records(shares: dict[str, list[float]], seeds: int = 3, budget: int = 100_000) -> pd.DataFrame:
    """Records of one condition whose methods' clean shares per scene are `shares` (each a
    multiple of 1 / seeds); a clean run's kept sequence becomes clean at 1,000 steps."""
    rows = []
    for method, per_scene in shares.items():
        runs = 1 if method == "line" else seeds
        for scene, share in enumerate(per_scene):
            for seed in range(runs):
                ok = seed < round(share * runs)
                rows.append({
                    "condition": "generalisation_1", "scene": scene, "scene_name": f"s{scene}",
                    "method": method, "seed": seed, "check": None, "objects": 6,
                    "corridor": True, "corridor_width_m": 0.2, "success": ok,
                    "strict_success": ok, "clean_success": ok, "steps": 1_000 if ok else budget,
                    "steps_to_success": 1_000 if ok else None,
                    "steps_to_strict": 1_000 if ok else None,
                    "steps_to_clean": 1_000 if ok else None, "iterations": 1,
                    "rollouts": 31, "stop": "clean" if ok else "budget", "init_cpu_s": 0.1,
                    "opt_cpu_s": 0.5, "cpu_s": 0.6, "setup_cpu_s": 0.2, "segments": 8,
                    "duration_s": 4.0, "start_ik_converged": True, "ik_converged": True,
                    "cost_initial": 100.0, "cost_final": 0.1 if ok else 50.0,
                    "error_horizontal_m": 0.01, "error_vertical_m": 0.01, "dropped": 0,
                    "boundary": 0, "toppled": 0, "target_toppled": False, "intruders": 0,
                    "near_hand": 0, "displaced": 0, "displacement_max_m": 0.0,
                    "contact_steps": 0, "obstacles_touched": 0, "max_force_n": 0.0,
                    "fixed_steps": 0, "plan": "approach > target",
                    "history_steps": [500, 1_000] if ok else [500, budget],
                    "history_cost": [100.0, 0.1 if ok else 50.0],
                    "history_flags": [0, 7 if ok else 0],
                })  # fmt: skip
    return pd.DataFrame(rows)


def _meta(scenes: int, seeds: int = 3, budget: int = 100_000) -> dict:
    optimiser = OptimiserParams(budget_steps=budget).model_dump(mode="json")
    return {
        "params": {"scenes": scenes, "seeds": seeds, "optimiser": optimiser, "speed_fraction": 0.8},
        "detection": [],
        "versions": {"python": "3"},
    }


def test_the_report_decides_a_clear_lead_and_says_what_it_cannot():
    n = 40
    hlp = [1.0] * 32 + [0.0] * 8
    records = _records({"hlp": hlp, "sto": [1 / 3] * n, "corridor": hlp[::-1], "line": [0.0] * n})
    result = report.build(records, _meta(n))
    assert result["run"] == "full"
    sto = result["comparison"]["generalisation_1"]["sto"]
    assert sto["difference"] == pytest.approx(0.8 - 1 / 3) and sto["verdict"] == "hlp"
    corridor = result["comparison"]["generalisation_1"]["corridor"]
    assert corridor["difference"] == pytest.approx(0.0) and corridor["verdict"] != "hlp"
    assert result["table"]["generalisation_1"]["hlp"]["clean_success_rate"] == pytest.approx(0.8)
    assert result["table"]["generalisation_1"]["hlp"]["runs"] == 3 * n
    # Every claim is in Holm's family, and each adjusted p is at least its raw one.
    assert all(v["holm_p"] >= v["p"] for v in result["family"].values() if v["p"] is not None)
    text = markdown.markdown(result)
    assert "HLP's lead over STO is not a lead over the free corridor" in text.split("##")[1]
    # Every run is clean after one iteration or never: flat over the budget's last quarter.
    assert result["last_quarter_rise"]["generalisation_1"] == pytest.approx(
        {"hlp": 0.0, "sto": 0.0, "corridor": 0.0, "line": 0.0}
    )
    assert set(result["seeds"]) == {"0", "1", "2"}
    # One condition of a full sweep: the other three's pre-registered claims count at p = 1.
    assert len(result["family"]) + len(result["pending"]) == 22 and len(result["pending"]) == 15
    alone = stats.holm({k: v["p"] for k, v in result["family"].items()})
    assert all(v["holm_p"] >= alone[k] for k, v in result["family"].items() if v["p"] is not None)
    assert "15 pre-registered ones of the conditions not yet run" in text


def test_a_small_run_is_labelled_smoke():
    records = _records({"hlp": [1.0, 0.0], "sto": [0.0, 0.0]})
    result = report.build(records, _meta(2))
    assert result["run"] == "smoke"
    assert "A smoke run that decides nothing" in markdown.markdown(result)


def test_verdicts_at_a_smaller_budget_read_the_history():
    records = _records({"hlp": [1.0] * 4, "sto": [1.0] * 4})
    start = report.at_iterations(records, 0)
    assert not start["clean_success"].any()  # clean only after the first iteration
    assert start["steps_to_clean"].isna().all() and (start["steps"] == 500).all()
    assert report.at_iterations(records, 1)["clean_success"].all()
