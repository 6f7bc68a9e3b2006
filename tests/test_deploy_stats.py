"""The robot sweep's paired statistics and decision rule on cases with known answers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.deploy import stats


def test_holm_adjusts_in_order_and_keeps_untested_conditions():
    adjusted = stats.holm({"a": 0.01, "b": 0.04, "c": 0.03, "d": None})
    assert adjusted == pytest.approx({"a": 0.03, "b": 0.06, "c": 0.06, "d": None})


def test_mcnemar_counts_and_exact_p():
    a = np.array([1] * 9 + [0] * 1 + [1] * 5 + [0] * 5, bool)
    b = np.array([0] * 9 + [1] * 1 + [1] * 5 + [0] * 5, bool)
    r = stats.mcnemar(a, b)
    assert (r["a_only"], r["b_only"], r["both"], r["neither"]) == (9, 1, 5, 5)
    assert r["mcnemar_p"] == pytest.approx(22 / 1024)  # 2 * P(X >= 9), X ~ B(10, 1/2)
    assert stats.mcnemar(a, a)["mcnemar_p"] is None  # no discordant scene: nothing to test


def test_the_paired_time_ratio_is_a_geometric_mean():
    t_b = np.array([10.0, 20.0, 40.0, 80.0])
    r = stats.time_ratio(t_b / 5, t_b)
    assert r["ratio"] == pytest.approx(0.2) and r["ci"] == pytest.approx([0.2, 0.2])
    mixed = stats.time_ratio(np.array([1.0, 4.0]), np.array([1.0, 1.0]))
    assert mixed["ratio"] == pytest.approx(2.0)  # sqrt(1 * 4)


def test_failures_are_censored_at_the_budget():
    rows = pd.DataFrame(
        {
            "scene": ["s0", "s1"],
            "strict_success": [True, False],
            "steps_to_strict": [5_000.0, np.nan],
            "step_cpu_us": [50.0, 40.0],
            "opt_cpu_s": [0.25, 3.0],
            "init_cpu_s": [0.5, 0.5],
        }
    )
    t = stats.censored_times(rows, budget_steps=100_000)
    assert t["steps"].tolist() == [5_000.0, 100_000.0]
    assert t["cpu_s"].tolist() == pytest.approx([0.75, 0.5 + 100_000 * 40e-6])


def test_anytime_share_solved_within_each_budget():
    rows = pd.DataFrame({"steps_to_strict": [100.0, 300.0, np.nan, np.nan]})
    share = stats.anytime(rows, np.array([0, 99, 100, 200, 300, 1000]))
    assert share.tolist() == [0.0, 0.0, 0.25, 0.25, 0.5, 0.5]


def _sweep(successes: dict[str, list[bool]], condition: str = "generalisation_1") -> pd.DataFrame:
    rows = []
    for method, solved in successes.items():
        for i, ok in enumerate(solved):
            rows.append(
                {
                    "condition": condition,
                    "scene": f"s{i}",
                    "method": method,
                    "strict_success": ok,
                    "steps_to_strict": 2_000.0 if ok else np.nan,
                    "step_cpu_us": 50.0,
                    "opt_cpu_s": 0.1 if ok else 5.0,
                    "init_cpu_s": 0.05,
                }
            )
    return pd.DataFrame(rows)


def test_a_clear_difference_is_decided_and_noise_is_not():
    clear = _sweep({"hlp": [True] * 80 + [False] * 20, "sto": [True] * 40 + [False] * 60})
    r = stats.compare(clear, budget_steps=240_000)["generalisation_1"]
    assert r["verdict"] == {"strict_success": "hlp", "faster": "hlp"}
    assert r["difference"] == pytest.approx(0.4)
    lo, hi = r["difference_ci"]
    assert 0.25 < lo < 0.4 < hi < 0.55
    noise = _sweep(
        {
            "hlp": [True, True, False, False, True, False],
            "sto": [True, False, True, False, False, False],
        }
    )
    r = stats.compare(noise, budget_steps=240_000)["generalisation_1"]
    assert r["verdict"]["strict_success"] is None and r["verdict"]["faster"] is None


def test_mcnemar_power_is_near_alpha_without_an_effect_and_high_with_a_large_one():
    assert stats.mcnemar_power(100, 0.1, 0.1) <= stats.ALPHA
    assert stats.mcnemar_power(100, 0.4, 0.05) > 0.99
