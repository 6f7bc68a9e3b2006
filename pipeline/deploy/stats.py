"""Paired statistics of the robot sweep, and the rule that decides a comparison.

Every method runs on the same scenes, so HLP and STO are compared scene by scene:

- strict success: McNemar's exact test (a two-sided binomial test on the scenes where
  exactly one method succeeds), Holm's correction over the conditions of the sweep;
- time to strict success: per scene, the simulation steps (deterministic) or CPU seconds up
  to the first strict success, a failure censored at the budget; the paired ratio
  HLP / STO is their geometric mean over scenes, with a percentile bootstrap interval over
  scenes at the Bonferroni level for the conditions;
- the anytime curve: the share of scenes solved (strict) within a budget of b steps, for
  every b up to the budget, from the one run.

The decision rule, fixed before the full sweep (docs/decisions.md): a condition is decided
for a method when its Holm-adjusted McNemar p is below ALPHA, otherwise not decided at this
n; a method is faster when the ratio's interval excludes 1. N is pre-registered from
`mcnemar_power`. Pure functions of the results table.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

ALPHA = 0.05  # the family-wise error rate over the sweep's conditions
BOOTSTRAP = 10_000  # resamples of scenes
SEED = 0  # the bootstrap's


def holm(pvalues: dict[str, float | None]) -> dict[str, float | None]:
    """Holm-adjusted p-values (None stays None: no discordant scene, nothing to test)."""
    named = sorted(((p, k) for k, p in pvalues.items() if p is not None))
    out: dict[str, float | None] = {k: None for k in pvalues}
    running, m = 0.0, len(named)
    for i, (p, k) in enumerate(named):
        running = max(running, min(1.0, (m - i) * p))
        out[k] = running
    return out


def mcnemar(a: np.ndarray, b: np.ndarray) -> dict:
    """Paired binary outcomes (n,) of methods a and b: the four counts, McNemar's exact p."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    only_a, only_b = int((a & ~b).sum()), int((~a & b).sum())
    p = stats.binomtest(only_a, only_a + only_b).pvalue if only_a + only_b else None
    return {
        "scenes": len(a),
        "both": int((a & b).sum()),
        "a_only": only_a,
        "b_only": only_b,
        "neither": int((~a & ~b).sum()),
        "difference": float(a.mean() - b.mean()) if len(a) else None,
        "mcnemar_p": None if p is None else float(p),
    }


def mcnemar_power(
    n: int, p_a_only: float, p_b_only: float, alpha: float = ALPHA, sims: int = 4000
) -> float:
    """The probability that McNemar's exact test at `alpha` rejects with n paired scenes,
    when a scene is 'a only' with probability p_a_only and 'b only' with p_b_only
    (simulated, seeded; each distinct pair of discordant counts is tested once)."""
    rng = np.random.default_rng(SEED)
    draws = rng.multinomial(n, [p_a_only, p_b_only, 1 - p_a_only - p_b_only], size=sims)
    pairs, which = np.unique(draws[:, :2], axis=0, return_inverse=True)
    rejects = np.array(
        [x + y > 0 and stats.binomtest(int(x), int(x + y)).pvalue < alpha for x, y in pairs]
    )
    return float(rejects[which.ravel()].mean())


def _percentile_interval(x: np.ndarray, level: float) -> list[float]:
    """Percentile bootstrap interval (BOOTSTRAP resamples, seeded) of the mean of x (n,)."""
    rng = np.random.default_rng(SEED)
    means = x[rng.integers(0, len(x), size=(BOOTSTRAP, len(x)))].mean(axis=1)
    q = (1 - level) / 2
    return [float(np.quantile(means, q)), float(np.quantile(means, 1 - q))]


def bootstrap_mean(x: np.ndarray, level: float = 0.95) -> list[float] | None:
    """Percentile bootstrap interval of a mean (None below 2 values): inside the data's
    range, unlike a t interval on a few skewed times."""
    x = np.asarray(x, float)
    return _percentile_interval(x, level) if len(x) >= 2 else None


def bootstrap_difference(a: np.ndarray, b: np.ndarray, level: float = 0.95) -> list[float]:
    """Percentile bootstrap interval (over scenes) of the paired difference of rates a - b."""
    d = np.asarray(a, float) - np.asarray(b, float)
    return _percentile_interval(d, level) if len(d) else [float("nan"), float("nan")]


def time_ratio(t_a: np.ndarray, t_b: np.ndarray, level: float = 0.95) -> dict:
    """The paired ratio of times to strict success (n,) (failures already censored): the
    geometric mean of t_a / t_b, the median ratio and a percentile bootstrap interval of
    the geometric mean."""
    log = np.log(np.asarray(t_a, float)) - np.log(np.asarray(t_b, float))
    if not len(log):
        return {"scenes": 0, "ratio": None, "median_ratio": None, "ci": None}
    return {
        "scenes": len(log),
        "ratio": float(np.exp(log.mean())),
        "median_ratio": float(np.exp(np.median(log))),
        "ci": [float(np.exp(x)) for x in _percentile_interval(log, level)],
        "level": level,
    }


def censored_times(rows: pd.DataFrame, budget_steps: int) -> pd.DataFrame:
    """Per scene of one method (rows of the results table): steps and CPU seconds to strict
    success, a failure censored at the budget (its CPU at the run's CPU per step)."""
    ok = rows["strict_success"].to_numpy(bool)
    steps = np.where(ok, rows["steps_to_strict"].fillna(0).to_numpy(float), budget_steps)
    per_step = rows["step_cpu_us"].fillna(0).to_numpy(float) * 1e-6
    opt_cpu = np.where(ok, rows["opt_cpu_s"].to_numpy(float), budget_steps * per_step)
    cpu = rows["init_cpu_s"].to_numpy(float) + opt_cpu
    return pd.DataFrame(
        {"scene": rows["scene"].to_numpy(), "steps": np.maximum(steps, 1.0), "cpu_s": cpu}
    )


def anytime(rows: pd.DataFrame, budgets: np.ndarray) -> np.ndarray:
    """The share of one method's scenes solved (strict) within each budget (steps)."""
    solved = rows["steps_to_strict"].dropna().to_numpy(float)
    n = len(rows)
    if not n:
        return np.zeros(len(budgets))
    return np.searchsorted(np.sort(solved), budgets, side="right") / n


def compare(df: pd.DataFrame, budget_steps: int, a: str = "hlp", b: str = "sto") -> dict[str, dict]:
    """Per condition: McNemar with Holm's correction, the paired difference's interval, the
    censored time ratios (steps and CPU) and the verdict of the decision rule."""
    out, raw = {}, {}
    conditions = list(dict.fromkeys(df["condition"]))
    level = 1 - ALPHA / max(1, len(conditions))
    for c in conditions:
        rows = df[df["condition"] == c]
        ra = rows[rows["method"] == a].set_index("scene")
        rb = rows[rows["method"] == b].set_index("scene")
        scenes = [s for s in ra.index if s in rb.index]
        if not scenes:
            continue
        ra, rb = ra.loc[scenes].reset_index(), rb.loc[scenes].reset_index()
        sa, sb = ra["strict_success"].to_numpy(bool), rb["strict_success"].to_numpy(bool)
        test = mcnemar(sa, sb)
        ta, tb = censored_times(ra, budget_steps), censored_times(rb, budget_steps)
        both = sa & sb
        out[c] = {
            **test,
            "difference_ci": bootstrap_difference(sa, sb),
            "steps_ratio": time_ratio(ta["steps"], tb["steps"], level),
            "cpu_ratio": time_ratio(ta["cpu_s"], tb["cpu_s"], level),
            "cpu_ratio_both_solved": time_ratio(ta["cpu_s"][both], tb["cpu_s"][both], level),
        }
        raw[c] = test["mcnemar_p"]
    for c, p in holm(raw).items():
        out[c]["holm_p"] = p
        out[c]["verdict"] = verdict(out[c], a, b)
    return out


def verdict(r: dict, a: str = "hlp", b: str = "sto") -> dict:
    """The decision rule in words: strict success decided for a or b, or not decided at n;
    time decided faster for a or b when the ratio's interval excludes 1."""
    p = r.get("holm_p")
    if p is not None and p < ALPHA:
        success = a if r["a_only"] > r["b_only"] else b
    else:
        success = None
    ci = (r.get("cpu_ratio") or {}).get("ci")
    if ci and ci[1] < 1:
        faster = a
    elif ci and ci[0] > 1:
        faster = b
    else:
        faster = None
    return {"strict_success": success, "faster": faster}
