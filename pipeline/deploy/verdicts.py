"""The robot sweep's verdicts from its records: HLP against each opponent (STO, the free
corridor) on clean success, HLP's speed against STO's, the paper's two Generalisation I
claims, Holm's correction over every claim tested and the decision rule (stats.py); the
whole analysis again on each seed alone."""

from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.deploy import outcome, stats
from pipeline.params import CONDITIONS

VERDICTS = {"success": outcome.SUCCESS, "strict_success": outcome.STRICT,
            "clean_success": outcome.CLEAN}  # fmt: skip
HEADLINE = "clean_success"
OPPONENTS = ("sto", "corridor")  # HLP is compared with each
CLAIM_SUCCESS_MARGIN = 0.10  # the paper (Table II): HLP's success at least STO's + 10 points
CLAIM_TIME_RATIO = 0.2  # the paper (Table II): HLP's planning time at most 1/5 of STO's


def _shares(rows: pd.DataFrame, column: str, scenes: list[int]) -> np.ndarray:
    """(scenes,) each scene's share of runs with `column` true, over its seeds."""
    by = rows.groupby("scene")[column].mean()
    return by.reindex(scenes).to_numpy(float)


def _effort(rows: pd.DataFrame, scenes: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Per scene: the mean steps to a clean success over the seeds that reached one (NaN if
    none did), and the same with each failure censored at the run's steps."""
    solved = rows[rows[HEADLINE]].groupby("scene")["steps_to_clean"].mean()
    censored = (
        rows.assign(effort=np.where(rows[HEADLINE], rows["steps_to_clean"], rows["steps"]))
        .groupby("scene")["effort"]
        .apply(lambda x: float(np.exp(np.log(np.maximum(x, 1)).mean())))
    )
    return solved.reindex(scenes).to_numpy(float), censored.reindex(scenes).to_numpy(float)


def compare(df: pd.DataFrame, condition: str, a: str, b: str, column: str = HEADLINE) -> dict:
    """a against b on a condition's scenes that both ran: the paired shares (stats)."""
    rows = df[df["condition"] == condition]
    ra, rb = rows[rows["method"] == a], rows[rows["method"] == b]
    scenes = sorted(set(ra["scene"]) & set(rb["scene"]))
    if not scenes:
        return {}
    out = stats.paired_shares(_shares(ra, column, scenes), _shares(rb, column, scenes))
    if b == "sto":
        sa, ca = _effort(ra, scenes)
        sb, cb = _effort(rb, scenes)
        both = np.isfinite(sa) & np.isfinite(sb)
        out["speed_both_solved"] = stats.log_ratio(sa[both], sb[both])
        out["speed_censored"] = stats.log_ratio(ca, cb)
        ea, eb = _cpu_effort(ra, scenes), _cpu_effort(rb, scenes)
        out["cpu_both_solved"] = stats.log_ratio(ea[both], eb[both])
    return out


def _cpu_effort(rows: pd.DataFrame, scenes: list[int]) -> np.ndarray:
    """Per scene: the mean CPU seconds (init + optimisation) of the clean runs (NaN: none)."""
    return rows[rows[HEADLINE]].groupby("scene")["cpu_s"].mean().reindex(scenes).to_numpy(float)


def _runs_by_scene(rows: pd.DataFrame, column: str) -> list[np.ndarray]:
    """A method's clean runs' `column` values, grouped by scene (every scene, maybe empty)."""
    clean = rows[rows[HEADLINE]]
    return [
        clean.loc[clean["scene"] == s, column].to_numpy(float) for s in sorted(set(rows["scene"]))
    ]


def paper_claims(df: pd.DataFrame, comparison: dict) -> dict:
    """The paper's two Generalisation I claims, tested on clean success and on the
    optimisers' effort in simulation steps (CPU seconds beside, init included)."""
    r = comparison.get("generalisation_1", {}).get("sto")
    if not r:
        return {}
    rows = df[df["condition"] == "generalisation_1"]
    ra, rb = rows[rows["method"] == "hlp"], rows[rows["method"] == "sto"]
    steps = stats.ratio_of_means(
        _runs_by_scene(ra, "steps_to_clean"), _runs_by_scene(rb, "steps_to_clean"),
        CLAIM_TIME_RATIO,
    )  # fmt: skip
    cpu = stats.ratio_of_means(
        _runs_by_scene(ra, "cpu_s"), _runs_by_scene(rb, "cpu_s"), CLAIM_TIME_RATIO
    )
    return {
        "success": {
            "claim": f"HLP's clean success >= STO's + {100 * CLAIM_SUCCESS_MARGIN:.0f} points",
            "difference": r["difference"],
            "difference_ci": r["difference_ci"],
            "p": r["p_margin"],
        },
        "time": {
            "claim": f"HLP's mean planning effort over its clean successes <= {CLAIM_TIME_RATIO:g} "
            "x STO's (simulation steps of the optimiser)",
            **steps,
            "cpu": cpu,
        },
    }


def _pending(comparison: dict) -> dict[str, float]:
    """The pre-registered claims of the conditions not yet run (a full sweep committed one
    condition at a time), each at p = 1: Holm's family is then the whole pre-registered one
    from the first condition on. Conservative: the real p-values, when they come, can only
    lower the Holm p of the claims already tested."""
    family = {}
    for c in (c for c in CONDITIONS if c not in comparison):
        for b in OPPONENTS:
            family[f"{c}/hlp-{b}/superiority"] = 1.0
            family[f"{c}/hlp-{b}/equivalence"] = 1.0
        family[f"{c}/hlp-sto/speed"] = 1.0
    return family


def _family(comparison: dict, claims: dict) -> dict[str, float | None]:
    """Every claim tested, named, with its raw p-value: Holm's family."""
    family = {}
    for c, pairs in comparison.items():
        for b, r in pairs.items():
            family[f"{c}/hlp-{b}/superiority"] = r["p_superiority"]
            family[f"{c}/hlp-{b}/equivalence"] = r["p_equivalence"]
            if b == "sto":
                family[f"{c}/hlp-sto/speed"] = r["speed_both_solved"]["p"]
    if claims:
        family["generalisation_1/paper/success_margin"] = claims["success"]["p"]
        family["generalisation_1/paper/time_ratio"] = claims["time"]["p"]
    return family


def verdicts(df: pd.DataFrame, preregistered: bool = False) -> dict:
    """The comparisons, the paper's claims, Holm over all of them and the decisions; with
    `preregistered` (the full sweep) over the pre-registered family, the claims of conditions
    not yet run counted at p = 1 (`_pending`)."""
    comparison = {}
    for c in [c for c in CONDITIONS if c in set(df["condition"])]:
        pairs = {b: compare(df, c, "hlp", b) for b in OPPONENTS}
        comparison[c] = {b: r for b, r in pairs.items() if r}
    claims = paper_claims(df, comparison)
    family = _family(comparison, claims)
    pending = _pending(comparison) if preregistered else {}
    adjusted = stats.holm({**family, **pending})
    for c, pairs in comparison.items():
        for b, r in pairs.items():
            r["holm_superiority"] = adjusted[f"{c}/hlp-{b}/superiority"]
            r["holm_equivalence"] = adjusted[f"{c}/hlp-{b}/equivalence"]
            r["verdict"] = stats.decide(
                r["holm_superiority"], r["holm_equivalence"], r["difference"], "hlp", b
            )
            if b == "sto":
                s = r["speed_both_solved"]
                s["holm_p"] = adjusted[f"{c}/hlp-sto/speed"]
                faster = s["holm_p"] is not None and s["holm_p"] < stats.ALPHA
                s["verdict"] = ("hlp" if s["ratio"] < 1 else "sto") if faster else None
    for name, claim in claims.items():
        key = "success_margin" if name == "success" else "time_ratio"
        claim["holm_p"] = adjusted[f"generalisation_1/paper/{key}"]
        claim["verdict"] = _claim_verdict(name, claim)
    return {
        "comparison": comparison,
        "claims": claims,
        "family": {k: {"p": family[k], "holm_p": adjusted[k]} for k in family},
        "pending": sorted(pending),  # claims of conditions not yet run, counted at p = 1
    }


def _claim_verdict(name: str, claim: dict) -> str:
    """'supported' when the one-sided test of the claim passes at Holm's level; 'contradicted'
    when its interval lies wholly on the other side; else 'not decided'."""
    if claim.get("holm_p") is not None and claim["holm_p"] < stats.ALPHA:
        return "supported"
    ci = claim.get("difference_ci") if name == "success" else claim.get("ci")
    if ci is None:
        return "not decided"
    if name == "success":
        return "contradicted" if ci[1] < CLAIM_SUCCESS_MARGIN else "not decided"
    return "contradicted" if ci[0] > CLAIM_TIME_RATIO else "not decided"


def seed_spread(df: pd.DataFrame) -> dict:
    """The verdicts of each optimiser seed alone (the line's one run with every seed)."""
    seeds = sorted(set(df.loc[df["method"] != "line", "seed"]))
    out = {}
    for s in seeds:
        alone = df[(df["seed"] == s) | (df["method"] == "line")]
        v = verdicts(alone)
        out[str(s)] = {
            c: {b: {"difference": r["difference"], "verdict": r["verdict"]} for b, r in p.items()}
            for c, p in v["comparison"].items()
        }
    return out
