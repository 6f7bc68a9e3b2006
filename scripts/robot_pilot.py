"""The robot sweep's pilot: the settings the full sweep uses, chosen on pilot scenes (the scene
generators' seed 101, never the sweep's seed 7), with the deploy stage's own task runner.

    python scripts/robot_pilot.py run NAME [--scenes 10] [--iterations 80] [--methods ...]
        [--update greedy|softmax] [--speed-fraction 0.8] [--conditions ...]
    python scripts/robot_pilot.py budget NAME          # the plateau of the anytime curves
    python scripts/robot_pilot.py ab NAME_A NAME_B      # two variants, method by method

`run` writes data/pilot/NAME.parquet (the records of every run, each to a generous iteration
cap with no step limit, so any smaller budget can be read from the runs' histories) and keeps
a cache in data/pilot/cache. `budget` prints, for iteration budgets on a grid, the largest
rise of a condition's and method's clean-success share over the budget's last quarter, each
method's pooled share and rise, and the CPU hours of a sweep at that budget. `ab` compares two
variants' clean successes and effort per method, at the lineage's 40 iterations, on the scenes
both ran. What the pilot
found and chose is in docs/robot.md ("Settings chosen on the pilot").
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline.deploy import run as deploy
from pipeline.deploy.outcome import CLEAN
from pipeline.deploy.tasks import Shared
from pipeline.params import CONDITIONS, DeployParams, OptimiserParams

PILOT_SEED = 101  # the pilot's scenes; the sweep's are params.yaml's deploy.seed (7)
FOLDER = Path("data/pilot")
LINEAGE_ITERATIONS = 40
GRID = [10, 20, 30, 40, 50, 60, 80]  # candidate budgets [iterations]


def run(args: argparse.Namespace) -> None:
    optimiser = OptimiserParams(iterations=args.iterations, budget_steps=10**9, update=args.update)
    params = DeployParams(
        conditions=tuple(args.conditions),
        scenes=args.scenes,
        seed=PILOT_SEED,
        methods=tuple(args.methods),
        optimiser=optimiser,
        speed_fraction=args.speed_fraction,
        power_scenes=0,
    )
    fold = Path(args.models) / "corrected" / "fold_0"
    models = deploy._models(fold, "corrected", 0) if "hlp" in args.methods else None
    tasks = deploy.plan_tasks(params, models)
    shared = Shared(optimiser, "corrected", models, 1, args.speed_fraction)
    found, counts = deploy.sweep(tasks, shared, params, FOLDER / "cache", quiet=False)
    rows = [found[t.key]["row"] for t in tasks if found[t.key]["row"] is not None]
    FOLDER.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(rows), FOLDER / f"{args.name}.parquet")
    print(f"{args.name}: {len(rows)} runs ({counts['cached']} from the cache)")


def _read(name: str) -> pd.DataFrame:
    df = pd.read_parquet(FOLDER / f"{name}.parquet")
    return df[df["check"].isna() & (df["method"] != "line")]


def budget(args: argparse.Namespace) -> None:
    """The budget in iterations: per candidate cap, the largest rise of a condition's and
    method's clean share over the cap's last quarter, each method's pooled rise, and what a
    sweep of `--runs` such runs would cost in CPU hours at the pilot's CPU per step."""
    df = _read(args.name)
    us = df["opt_cpu_s"].sum() / df["steps"].sum()
    print(f"{args.name}: {len(df)} runs, {1e6 * us:.1f} CPU us a step")
    for cap in GRID:
        start = cap - cap // 4
        cells, pooled = {}, {}
        for key, g in df.groupby(["condition", "method"]):
            cells[key] = _at_iteration(g, cap)[0].mean() - _at_iteration(g, start)[0].mean()
        for m, g in df.groupby("method"):
            pooled[m] = (_at_iteration(g, cap)[0].mean(), _at_iteration(g, start)[0].mean())
        steps = np.mean(_at_iteration(df, cap)[1])
        worst = max(cells, key=cells.get)
        text = ", ".join(f"{m} {a:.2f} ({100 * (a - b):+.0f})" for m, (a, b) in pooled.items())
        print(
            f"  {cap:>2} iterations: largest cell rise {100 * cells[worst]:+.0f} points {worst}; "
            f"pooled clean (rise): {text}; {args.runs} runs ~ "
            f"{args.runs * steps * us / 3600 / 2:.1f} h on 2 cores"
        )


def _at_iteration(df: pd.DataFrame, iteration: int) -> tuple[np.ndarray, np.ndarray]:
    """Each run's kept verdict (clean) and steps simulated after `iteration` iterations (or
    where it stopped before)."""
    last = [min(iteration, len(f) - 1) for f in df["history_flags"]]
    clean = np.array([bool(f[i] & CLEAN) for f, i in zip(df["history_flags"], last, strict=True)])
    steps = np.array([s[i] for s, i in zip(df["history_steps"], last, strict=True)])
    return clean, steps


def ab(args: argparse.Namespace) -> None:
    a, b = _read(args.a), _read(args.b)
    keys = ["condition", "scene", "method", "seed"]
    both = a[keys].merge(b[keys], on=keys)
    print(f"{args.a} against {args.b}: {len(both)} paired runs, at {LINEAGE_ITERATIONS} iterations")
    for m in sorted(set(both["method"])):
        pick = both[both["method"] == m]
        ra = a.merge(pick, on=keys).sort_values(keys)
        rb = b.merge(pick, on=keys).sort_values(keys)
        (ca, sa), (cb, sb) = (
            _at_iteration(ra, LINEAGE_ITERATIONS),
            _at_iteration(rb, LINEAGE_ITERATIONS),
        )
        print(
            f"  {m}: clean {ca.mean():.2f} ({args.a}) against {cb.mean():.2f} ({args.b}), "
            f"difference {ca.mean() - cb.mean():+.2f} over {len(pick)} runs "
            f"({int((ca & ~cb).sum())} only {args.a}, {int((cb & ~ca).sum())} only {args.b}); "
            f"mean steps a run {sa.mean():,.0f} against {sb.mean():,.0f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run")
    p.add_argument("name")
    p.add_argument("--scenes", type=int, default=10)
    p.add_argument("--iterations", type=int, default=80)
    p.add_argument("--methods", nargs="+", default=["hlp", "sto", "corridor"])
    p.add_argument("--conditions", nargs="+", default=list(CONDITIONS))
    p.add_argument("--update", default="greedy", choices=["greedy", "softmax"])
    p.add_argument("--speed-fraction", type=float, default=DeployParams().speed_fraction)
    p.add_argument("--models", default="models")
    p.set_defaults(func=run)
    p = sub.add_parser("budget")
    p.add_argument("name")
    p.add_argument("--runs", type=int, default=1080, help="optimised runs of the sweep")
    p.set_defaults(func=budget)
    p = sub.add_parser("ab")
    p.add_argument("a")
    p.add_argument("b")
    p.set_defaults(func=ab)
    args = ap.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
