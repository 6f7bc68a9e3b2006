"""Paired statistics of the robot sweep, and the rule that decides a comparison.

The paired unit is the scene: every method runs on the same scenes, an optimised method
with several optimiser seeds a scene, so a scene's result is its share of successful runs
over the seeds. For two methods a and b on n scenes, d_i = share_a,i - share_b,i:

- superiority: a two-sided one-sample t-test of mean(d) = 0;
- equivalence: two one-sided t-tests (TOST) of |mean(d)| >= `MARGIN`, p the larger of the two;
- the interval of mean(d): a percentile bootstrap over scenes (`BOOTSTRAP` resamples);
- speed over the scenes both solve: per scene the mean steps to a clean success over the
  seeds that reached one, the log ratio a / b tested by a two-sided t-test, its geometric
  mean with a bootstrap interval; the ratio over every scene (a failure censored at the
  budget) is reported beside it, not tested, since it mostly restates success;
- the paper's time claim, as the paper states it: the mean planning effort over a method's
  successful runs, a / b, with a bootstrap interval over scenes and a one-sided bootstrap p.

Holm's correction runs over every claim tested (`holm`), and `decide` turns the adjusted
p-values into a verdict. Pure functions of arrays and the results table.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

ALPHA = 0.05  # the family-wise error rate over every claim tested
MARGIN = 0.10  # the equivalence margin on a success share (10 points)
BOOTSTRAP = 10_000  # resamples of scenes
SEED = 0  # the bootstrap's


def holm(pvalues: dict[str, float | None]) -> dict[str, float | None]:
    """Holm-adjusted p-values (None stays None: nothing to test)."""
    named = sorted((p, k) for k, p in pvalues.items() if p is not None)
    out: dict[str, float | None] = {k: None for k in pvalues}
    running, m = 0.0, len(named)
    for i, (p, k) in enumerate(named):
        running = max(running, min(1.0, (m - i) * p))
        out[k] = running
    return out


def _t_p(d: np.ndarray, null: float, alternative: str) -> float:
    """The t-test p of mean(d) against `null` ('two-sided', 'greater', 'less'); 0 or 1 when
    every d is the same (the t statistic is then undefined)."""
    if len(d) < 2:
        return 1.0
    if np.ptp(d) <= 1e-12 * max(1.0, float(np.abs(d).max())):  # no spread: no t statistic
        diff = float(d.mean()) - null
        hit = {"two-sided": diff != 0, "greater": diff > 0, "less": diff < 0}[alternative]
        return 0.0 if hit else 1.0
    return float(stats.ttest_1samp(d, null, alternative=alternative).pvalue)


def bootstrap_mean(x: np.ndarray, level: float = 0.95) -> list[float] | None:
    """Percentile bootstrap interval (over the values) of a mean; None below 2 values."""
    x = np.asarray(x, float)
    if len(x) < 2:
        return None
    rng = np.random.default_rng(SEED)
    means = x[rng.integers(0, len(x), size=(BOOTSTRAP, len(x)))].mean(axis=1)
    q = (1 - level) / 2
    return [float(np.quantile(means, q)), float(np.quantile(means, 1 - q))]


def _no_spread(d: np.ndarray) -> bool:
    return bool(np.ptp(d) <= 1e-12 * max(1.0, float(np.abs(d).max())))


def paired_shares(a: np.ndarray, b: np.ndarray) -> dict:
    """Two methods' success shares on the same n scenes (n,): the difference, its bootstrap
    interval, the superiority and equivalence p-values, and the scene counts.

    When every scene has the same d the t statistic is undefined; then superiority is the
    sign test's p (2 x 0.5^n, or 1 for d = 0), and equivalence the exact bound 0.9^n: with
    |d| <= 1, a mean |d| of at least MARGIN makes a scene differ with probability at least
    MARGIN, so n tied scenes have probability at most (1 - MARGIN)^n.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = a - b
    n = len(d)
    out = {
        "scenes": n,
        "a": float(a.mean()) if n else None,
        "b": float(b.mean()) if n else None,
        "difference": float(d.mean()) if n else None,
        "difference_ci": bootstrap_mean(d),
        "sd": float(d.std(ddof=1)) if n > 1 else None,
        "a_ahead": int((d > 0).sum()),
        "b_ahead": int((d < 0).sum()),
        "tied": int((d == 0).sum()),
        "p_superiority": None,
        "p_equivalence": None,
        "p_margin": None,
    }
    if not n:
        return out
    if _no_spread(d):
        tied = abs(float(d.mean())) <= 1e-12
        out["p_superiority"] = 1.0 if tied else min(1.0, 2 * 0.5**n)
        out["p_equivalence"] = (
            float((1 - MARGIN) ** n)
            if tied
            else (0.0 if abs(float(d.mean())) < MARGIN and n >= 2 else 1.0)
        )
    else:
        out["p_superiority"] = _t_p(d, 0.0, "two-sided")
        out["p_equivalence"] = max(_t_p(d, -MARGIN, "greater"), _t_p(d, MARGIN, "less"))
    out["p_margin"] = _t_p(d, MARGIN, "greater")
    return out


def detectable(sd: float | None, n: int, alpha: float, power: float = 0.8) -> float | None:
    """The difference a two-sided paired t-test at `alpha` finds with `power` on n scenes
    whose per-scene differences have standard deviation `sd` (normal approximation)."""
    if sd is None or n < 2:
        return None
    z = stats.norm.ppf(1 - alpha / 2) + stats.norm.ppf(power)
    return float(z * sd / np.sqrt(n))


def log_ratio(a: np.ndarray, b: np.ndarray) -> dict:
    """Per-scene efforts (n,) of two methods, both > 0: the geometric mean of a / b with a
    bootstrap interval, its median and the two-sided t-test of the log ratio."""
    log = np.log(np.asarray(a, float)) - np.log(np.asarray(b, float))
    if not len(log):
        return {"scenes": 0, "ratio": None, "ci": None, "median_ratio": None, "p": None}
    ci = bootstrap_mean(log)
    return {
        "scenes": len(log),
        "ratio": float(np.exp(log.mean())),
        "ci": None if ci is None else [float(np.exp(x)) for x in ci],
        "median_ratio": float(np.exp(np.median(log))),
        "p": _t_p(log, 0.0, "two-sided"),
    }


def ratio_of_means(a: list[np.ndarray], b: list[np.ndarray], bound: float) -> dict:
    """The paper's time claim: mean effort over a's successful runs / the same of b's, the
    runs grouped by scene (lists of per-scene arrays, one per scene, possibly empty); a
    bootstrap over scenes gives its interval and the one-sided p of 'ratio <= bound'."""
    n = len(a)
    flat_a, flat_b = np.concatenate(a) if n else [], np.concatenate(b) if n else []
    if not len(flat_a) or not len(flat_b):
        return {"ratio": None, "ci": None, "p": None, "runs_a": len(flat_a), "runs_b": len(flat_b)}
    sums = np.array([[x.sum(), len(x), y.sum(), len(y)] for x, y in zip(a, b, strict=True)])
    rng = np.random.default_rng(SEED)
    pick = sums[rng.integers(0, n, size=(BOOTSTRAP, n))].sum(axis=1)  # (B, 4)
    valid = (pick[:, 1] > 0) & (pick[:, 3] > 0)
    ratios = (pick[valid, 0] / pick[valid, 1]) / (pick[valid, 2] / pick[valid, 3])
    return {
        "ratio": float(flat_a.mean() / flat_b.mean()),
        "ci": [float(np.quantile(ratios, 0.025)), float(np.quantile(ratios, 0.975))],
        "p": float((np.sum(ratios >= bound) + 1) / (len(ratios) + 1)),
        "runs_a": len(flat_a),
        "runs_b": len(flat_b),
    }


def decide(p_superiority: float | None, p_equivalence: float | None, difference: float | None,
           a: str, b: str) -> str | None:  # fmt: skip
    """The decision rule on Holm-adjusted p-values: `a` or `b` (the one ahead) when
    superiority is shown, 'equivalent' when equivalence within MARGIN is, else None (not
    decided at this n)."""
    if p_superiority is not None and p_superiority < ALPHA and difference:
        return a if difference > 0 else b
    if p_equivalence is not None and p_equivalence < ALPHA:
        return "equivalent"
    return None
