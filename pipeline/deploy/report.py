"""Tables II and III from the deploy records: every number of robot.json, from the records
table and its metadata alone (`build`), so a committed records file rewrites the report.

Per condition and method: the three success definitions (shares over scenes, each scene
its share over the optimiser seeds, with bootstrap intervals over scenes), planning effort
over clean successes in simulation steps (CPU seconds beside), side effects and why the
searches stopped. Per condition, HLP against each opponent (STO, the free corridor) on clean
success, and HLP's speed against STO's over the scenes both solve (stats.py); the paper's
two Generalisation I claims; Holm's correction over every claim tested; the verdicts again
from each seed alone, and at half the budget; the anytime curves; the power checks.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.deploy import outcome, stats, world
from pipeline.deploy.verdicts import HEADLINE, VERDICTS, _shares, seed_spread, verdicts
from pipeline.params import CONDITIONS, METHODS

# The paper's Tables II and III (success [%], init / opt / total time [s], mean over successes).
PAPER = {
    "generalisation_1": {
        "hlp": {"success": 0.94, "init_s": 0.59, "opt_s": 0.97, "total_s": 1.56},
        "sto": {"success": 0.84, "init_s": 0.04, "opt_s": 17.84, "total_s": 17.88},
    },
    "generalisation_2_5": {
        "hlp": {"success": 0.93, "init_s": 0.60, "total_s": 2.30},
        "sto": {"success": 0.96, "total_s": 1.85},
    },
    "generalisation_2_7": {
        "hlp": {"success": 0.93, "init_s": 0.61, "total_s": 3.26},
        "sto": {"success": 0.96, "total_s": 3.68},
    },
    "generalisation_2_9": {
        "hlp": {"success": 0.95, "init_s": 0.63, "total_s": 6.53},
        "sto": {"success": 0.98, "total_s": 4.98},
    },
}
PREREGISTERED_SCENES = 30  # N a condition of the full sweep (reports/full/design.md)
FORCE_LIMIT = outcome.FORCE_LIMIT
DEFINITIONS = {
    "success": (
        f"at the final state the target's centre within {world.PREGRASP_RADIUS} m "
        f"horizontally and {world.PREGRASP_HEIGHT} m vertically of the gripper's pinch site, "
        "and no object off the table (the paper's)"
    ),
    "strict_success": (
        "success, and no obstacle inside the pre-grasp region or between the fingers (true "
        "pose), no obstacle toppled (leaning > 45 degrees), no object over the table's edge, "
        "the target upright"
    ),
    "clean_success": (
        "strict success, and along the whole run the robot never touched the table or the "
        f"floor and never pushed an object with {FORCE_LIMIT:.0f} N or more (the lineage's "
        "force threshold) (the headline)"
    ),
}


def _interval(shares: np.ndarray) -> list[float] | None:
    return stats.bootstrap_mean(shares)


def method_summary(g: pd.DataFrame) -> dict:
    """One cell of Tables II-III: a method's runs on a condition's scenes."""
    scenes = sorted(set(g["scene"]))
    out = {"scenes": len(scenes), "runs": len(g), "seeds": int(g["seed"].nunique())}
    for name in VERDICTS:
        shares = _shares(g, name, scenes)
        out[f"{name}_rate"] = float(shares.mean())
        out[f"{name}_ci"] = _interval(shares)
        out[f"{name}_runs"] = int(g[name].sum())
    out["interval"] = "95% percentile bootstrap over scenes"
    clean = g[g[HEADLINE]]
    out["steps_to_clean_mean"] = float(clean["steps_to_clean"].mean()) if len(clean) else None
    out["steps_to_clean_ci"] = stats.bootstrap_mean(clean["steps_to_clean"].to_numpy(float))
    for k in ("init_cpu_s", "opt_cpu_s", "cpu_s"):
        out[f"{k}_clean_mean"] = float(clean[k].mean()) if len(clean) else None
    out["cpu_s_all_runs"] = float(g["cpu_s"].sum())
    opt = g[g["opt_cpu_s"] > 0]
    out["step_cpu_us"] = (
        float(1e6 * opt["opt_cpu_s"].sum() / opt["steps"].sum()) if len(opt) else None
    )
    out["iterations_mean"] = float(g["iterations"].mean())
    out["stops"] = {k: int(v) for k, v in g["stop"].value_counts().sort_index().items()}
    out["at_budget"] = int((g["stop"].isin(["budget", "iterations"])).sum())
    out["rollout_steps_mean"] = float(
        np.mean([h[0] for h in g["history_steps"]]) if len(g) else 0.0
    )
    out["duration_s_mean"] = float(g["duration_s"].mean())
    out["toppled_runs"] = int((g["toppled"] > 0).sum())
    out["dropped_runs"] = int((g["dropped"] > 0).sum())
    out["boundary_runs"] = int((g["boundary"] > 0).sum())
    out["intruder_runs"] = int((g["intruders"] > 0).sum())
    out["target_toppled_runs"] = int(g["target_toppled"].sum())
    out["fixed_contact_runs"] = int((g["fixed_steps"] > 0).sum())
    out["force_over_limit_runs"] = int((g["max_force_n"] >= FORCE_LIMIT).sum())
    out["strict_not_clean_runs"] = int((g["strict_success"] & ~g["clean_success"]).sum())
    # The search kept a sequence its rollout found clean, but executed again from the start
    # it was not: the run counts as its execution says (a failure); counted, not hidden.
    rollout_clean = np.array([bool(f[-1] & outcome.CLEAN) for f in g["history_flags"]], bool)
    out["replay_not_clean_runs"] = int((rollout_clean & ~g["clean_success"].to_numpy()).sum())
    out["displaced_mean"] = float(g["displaced"].mean())
    return out


def _kept_at(history: pd.Series, iteration: int) -> list:
    """Each run's history entry after `iteration` iterations (its last, if it stopped
    before)."""
    return [h[min(iteration, len(h) - 1)] for h in history]


def at_iterations(df: pd.DataFrame, iteration: int) -> pd.DataFrame:
    """The runs as they stood after `iteration` iterations: each run's verdicts are its kept
    sequence's there, its steps and steps to each verdict cut there."""
    out = df.copy()
    steps = np.array(_kept_at(df["history_steps"], iteration), float)
    flags = np.array(_kept_at(df["history_flags"], iteration), int)
    for name, bit in VERDICTS.items():
        out[name] = (flags & bit) > 0
        key = "steps_to_" + {"success": "success", "strict_success": "strict"}.get(name, "clean")
        out[key] = df[key].where(df[key] <= steps)
    out["steps"] = steps
    out["iterations"] = np.minimum(df["iterations"], iteration)
    return out


def anytime(df: pd.DataFrame, iterations: int) -> list[dict]:
    """(condition, method, iterations, share) of runs whose kept sequence is a clean success
    after each number of iterations up to the budget (the line: its one rollout)."""
    out = []
    for (c, m), g in df.groupby(["condition", "method"], sort=False):
        flags = g["history_flags"]
        for i in range(iterations + 1):
            share = float(np.mean([(f & outcome.CLEAN) > 0 for f in _kept_at(flags, i)]))
            out.append({"condition": c, "method": m, "iterations": i, "share": round(share, 4)})
    return out


def last_quarter(curves: list[dict], iterations: int) -> dict:
    """{condition: {method: the rise of the clean share over the budget's last quarter}}."""
    start = iterations - iterations // 4
    at = {(x["condition"], x["method"], x["iterations"]): x["share"] for x in curves}
    out: dict = {}
    for c, m, _ in at:
        out.setdefault(c, {})[m] = round(at[(c, m, iterations)] - at[(c, m, start)], 4)
    return out


def _check_rows(df: pd.DataFrame, check: str) -> pd.DataFrame:
    return df[df["check"] == check]


def power_checks(df: pd.DataFrame, detection: list[dict]) -> dict:
    """The evaluator's discrimination checks (power.py) from their runs in the records."""
    from pipeline.deploy import power

    out = {}
    floor = df[(df["method"] == "line") & (df["condition"] == "generalisation_1")]
    if len(floor):
        k, n = int(floor["strict_success"].sum()), len(floor)
        ci = wilson(k, n)
        out["line_floor"] = {
            "summary": f"the straight line without optimisation reaches strict success in {k} of "
            f"{n} Generalisation I scenes ({k / n:.0%}, 95% Wilson interval {ci[0]:.0%}-"
            f"{ci[1]:.0%}; at most {power.FLOOR_MAX:.0%} expected)",
            "holds": k / n <= power.FLOOR_MAX,
            "shown": ci[1] <= power.FLOOR_MAX,
            "scenes": n,
            "strict_successes": k,
        }
    im = _check_rows(df, "immovable_line")
    if len(im):
        k = int(im["success"].sum())
        out["immovable_line"] = {
            "summary": f"with the obstacles on the straight line immovable "
            f"({power.IMMOVABLE_MASS:.0f} kg), the line succeeds in {k} of {len(im)} scenes "
            "(0 expected)",
            "holds": k == 0,
            "scenes": len(im),
            "successes": k,
        }
    fc = _check_rows(df, "free_corridor")
    if len(fc):
        k = int(fc["strict_success"].sum())
        out["free_corridor"] = {
            "summary": f"the free corridor's sequence, no optimisation, reaches strict success "
            f"in {k} of {len(fc)} scenes that have one (more than {power.CORRIDOR_MIN:.0%} "
            "expected)",
            "holds": k / len(fc) > power.CORRIDOR_MIN,
            "scenes": len(fc),
            "strict_successes": k,
        }
    right = [
        c["success"] == c["success_expected"] and c["strict_success"] == c["strict_expected"]
        for c in detection
    ]
    out["detection"] = {
        "summary": f"success detection right on {sum(right)} of {len(detection)} hand-set "
        "final states",
        "holds": all(right),
        "cases": detection,
    }
    return out


def wilson(k: int, n: int, z: float = 1.96) -> list[float] | None:
    """95% Wilson score interval [low, high] of k successes in n trials (None for n = 0)."""
    if n == 0:
        return None
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    low = 0.0 if k == 0 else float(max(0.0, centre - half))
    return [low, 1.0 if k == n else float(min(1.0, centre + half))]


def build(records: pd.DataFrame, meta: dict) -> dict:
    """robot.json: every number of the report, from the records and their metadata."""
    params = meta["params"]
    budget = params["optimiser"]["iterations"]
    sweep = records[records["check"].isna()]
    table = {}
    for c in [c for c in CONDITIONS if c in set(sweep["condition"])]:
        rows = sweep[sweep["condition"] == c]
        table[c] = {
            m: method_summary(rows[rows["method"] == m])
            for m in METHODS
            if (rows["method"] == m).any()
        }
    n = min((r["scenes"] for t in table.values() for r in t.values()), default=0)
    full = n >= PREREGISTERED_SCENES
    decided = verdicts(sweep, preregistered=full)
    curves = anytime(sweep, budget)
    half = verdicts(at_iterations(sweep, budget // 2), preregistered=full)
    detectable = {
        c: {
            b: stats.detectable(r["sd"], r["scenes"], stats.ALPHA / max(1, _tests(decided)))
            for b, r in p.items()
        }
        for c, p in decided["comparison"].items()
    }
    return {
        "run": "full" if full else "smoke",
        "params": params,
        "models": meta.get("models"),
        "definitions": DEFINITIONS,
        "headline": HEADLINE,
        "table": table,
        **decided,
        "at_half_budget": {
            c: {b: {"difference": r["difference"], "verdict": r["verdict"]} for b, r in p.items()}
            for c, p in half["comparison"].items()
        },
        "seeds": seed_spread(sweep),
        "anytime": curves,
        "last_quarter_rise": last_quarter(curves, budget),
        "detectable_difference": detectable,
        "power": power_checks(records, meta.get("detection", [])),
        "paper": PAPER,
        "sweep_cpu_s": float(records["cpu_s"].sum() + records["setup_cpu_s"].sum()),
        "versions": meta.get("versions", {}),
    }


def without_cpu(value):
    """`value` (robot.json's parts) with every CPU-second figure left out: a smoke run's
    report is tracked, and a rerun must give its bytes again (the figures go to
    reports/timings/deploy.json)."""
    if isinstance(value, dict):
        return {k: without_cpu(v) for k, v in value.items() if "cpu" not in k}
    if isinstance(value, list):
        return [without_cpu(v) for v in value]
    return value


def _tests(decided: dict) -> int:
    """The size of Holm's family: the claims tested and those pending."""
    return len(decided["family"]) + len(decided.get("pending", ()))


def metrics(result: dict) -> dict:
    """`dvc metrics show`: each method's clean-success share per condition, with n."""
    run = f"robot_{result['run']}_run"  # robot_smoke_run: 3 scenes, decides nothing
    out = {}
    for c, methods in result["table"].items():
        for m, r in methods.items():
            out[f"{run}.{c}.{m}.clean_success"] = round(r["clean_success_rate"], 4)
        out[f"{run}.{c}.scenes"] = next(iter(methods.values()))["scenes"]
    return out


def anytime_table(result: dict) -> pd.DataFrame:
    """The anytime curves as the DVC plot's CSV."""
    return pd.DataFrame(result["anytime"], columns=["condition", "method", "iterations", "share"])
