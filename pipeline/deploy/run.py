"""The deploy stage: HLP, STO and the straight line on seeded robot scenes, Tables II-III.

Every (scene, method) is an independent task (`tasks.run_task`), run on Ray (`parallel`)
and cached as it finishes (`cache`): a killed sweep resumes, a larger one reuses the
smaller one's runs. The power checks of the evaluator (`power`) run beside the sweep.
Outputs: data/deployed/results.parquet and scenes.json, reports/robot.json, robot.md and
robot_success.png, logs/deploy.rrd.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import parallel, schemas, timings
from pipeline.atomic import atomic_dir, atomic_file, claims
from pipeline.deploy import cache, power, report, world
from pipeline.deploy.scenes import RobotScene, make_scene
from pipeline.deploy.tasks import Task, run_task
from pipeline.params import CONDITIONS, METHODS, DeployParams
from pipeline.provenance import footer, stamped
from pipeline.train.adapter import TrainedModels

SETTINGS = ("mode", "samples", "budget_steps", "noise", "patience", "wall_cap", "update")
DEFINITIONS = {
    "success": (
        f"at the final state the target's centre within {world.PREGRASP_RADIUS} m "
        f"horizontally and {world.PREGRASP_HEIGHT} m vertically of the gripper's pinch site, "
        "and no object off the table"
    ),
    "strict_success": (
        "success, and no obstacle inside the pre-grasp region or between the fingers (true "
        "pose), no obstacle toppled (leaning > 45 degrees), no object over the table's edge, "
        "the target upright"
    ),
}


def _models(folder: Path, mode: str, fold: int) -> dict:
    """The fold's model files as bytes, sent to every worker once, and their fingerprint;
    their cards checked here first (a damaged or misplaced fold is one line, not a worker's
    traceback)."""
    TrainedModels(folder, mode, fold)
    files = {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}
    return {"files": files, "fingerprint": cache.folder_fingerprint(folder)}


def task_seed(seed: int, condition: str, index: int, method: str) -> tuple[int, int, int, int]:
    """The optimiser's seed of one run: the sweep's seed, the scene's condition and index
    within it, the method; the same whatever else the sweep runs, so a smaller sweep is a
    prefix of a larger one run for run (the index was once the position in the whole
    sweep's list, which made a Generalisation II run depend on the sweep's size)."""
    return (seed, CONDITIONS.index(condition), index, METHODS.index(method))


def sweep(
    scenes: list[tuple[int, RobotScene]],
    params: DeployParams,
    models_dir: Path,
    cache_dir: Path,
    quiet: bool = False,
) -> tuple[dict, dict]:
    """Every method on every (index within its condition, scene), from the cache where it
    can: ({(scene, method): record}, counts of cached and run tasks)."""
    store = cache.ResultCache(cache_dir)
    store.sweep_temporaries()
    models = _models(models_dir, params.mode, params.fold) if "hlp" in params.methods else None
    code = {m: cache.code_fingerprint(m) for m in params.methods}
    settings = {k: getattr(params, k) for k in SETTINGS}
    records, todo = {}, []
    for index, scene in scenes:
        for m in params.methods:
            fingerprint = models["fingerprint"] if m == "hlp" else None
            seed = task_seed(params.seed, scene.condition, index, m)
            k = cache.key(scene.to_dict(), m, settings, fingerprint, code[m], seed)
            record = store.get(scene.name, m, k)
            if record is None:
                todo.append(Task(scene.to_dict(), m, seed, k))
            else:
                records[(scene.name, m)] = record
    cached = len(records)
    t0 = time.perf_counter()
    for (task,), record in parallel.run_tasks(
        run_task,
        [(t,) for t in todo],
        workers=params.workers,
        backend="ray",
        address=params.ray_address,
        desc="deploy",
        unit="run",
        quiet=quiet,
        shared={"settings": settings, "models": models, "threads": params.threads},
    ):
        name = task.scene["name"]
        store.put(name, task.method, task.key, record)
        records[(name, task.method)] = record
    seconds = time.perf_counter() - t0
    return records, {
        "cached": cached,
        "ran": len(todo),
        "seconds": seconds,
        "runs_per_minute": 60 * len(todo) / seconds if todo and seconds > 0 else None,
    }


def power_checks(params: DeployParams, line_rows: pd.DataFrame) -> dict:
    """The evaluator's discrimination checks (power.py) as robot.json's `power` section:
    the floor from the sweep's line runs, the others on the first `power_scenes`
    Generalisation I scenes."""
    probe = [make_scene("generalisation_1", params.seed, i) for i in range(params.power_scenes)]
    out = {}
    floor = line_rows[line_rows["condition"] == "generalisation_1"]
    if len(floor):
        k = int(floor["strict_success"].sum())
        rate = k / len(floor)
        ci = report.wilson(k, len(floor))
        out["line_floor"] = {
            "summary": (
                f"the straight line without optimisation reaches strict success in {k} of "
                f"{len(floor)} Generalisation I scenes ({rate:.0%}, 95% interval "
                f"{ci[0]:.0%}-{ci[1]:.0%}; at most {power.FLOOR_MAX:.0%} expected)"
            ),
            "holds": rate <= power.FLOOR_MAX,
            "shown": ci[1] <= power.FLOOR_MAX,  # the whole interval within the limit
            "scenes": len(floor),
            "strict_successes": k,
            "strict_rate": rate,
            "strict_ci": ci,
        }
    if probe:
        im = power.immovable_line(probe)
        out["immovable_line"] = {
            "summary": (
                f"with the obstacles on the straight line immovable ({power.IMMOVABLE_MASS:.0f} "
                f"kg), the line succeeds in {im['successes']} of {im['scenes']} scenes "
                "(0 expected)"
            ),
            "holds": im["successes"] == 0,
            **im,
        }
        cr = power.corridor_runs(probe)
        rate = cr["strict_rate"]
        out["free_corridor"] = {
            "summary": (
                f"a sequence through the known free corridor, no optimisation, reaches strict "
                f"success in {cr['strict_successes']} of {cr['scenes']} scenes that have one "
                f"(more than {power.CORRIDOR_MIN:.0%} expected)"
            ),
            "holds": rate is not None and rate > power.CORRIDOR_MIN,
            **cr,
        }
    cases = power.detection_cases()
    right = [
        c["success"] == c["success_expected"] and c["strict_success"] == c["strict_expected"]
        for c in cases
    ]
    out["detection"] = {
        "summary": f"success detection right on {sum(right)} of {len(cases)} hand-set final states",
        "holds": all(right),
        "cases": cases,
    }
    return out


@claims("deploy", out="out_dir", inputs=("models_dir",))
def run(
    models_dir: str | Path,
    out_dir: str | Path,
    reports_dir: str | Path,
    params: DeployParams,
    rrd: str | Path | None = None,
    quiet: bool = False,
    cache_dir: str | Path = "data/deploy_cache",
) -> dict:
    """Run every scene of `params`; write results.parquet, scenes.json, robot.json/.md/.png."""
    t0 = time.perf_counter()
    fold = Path(models_dir) / params.mode / f"fold_{params.fold}"
    indexed = [
        (i, make_scene(c, params.seed, i)) for c in params.conditions for i in range(params.scenes)
    ]
    scenes = [s for _, s in indexed]
    records, counts = sweep(indexed, params, fold, Path(cache_dir), quiet)
    order = [(s.name, m) for s in scenes for m in params.methods]
    df = pd.DataFrame([records[k]["row"] for k in order])
    table, comparison = report.summarise(df, params.budget_steps)
    checks = power_checks(params, df[df["method"] == "line"])
    curves = report.anytime(df, params.budget_steps)
    result = {
        "params": params.model_dump(mode="json"),
        "models": str(fold),
        "definitions": DEFINITIONS,
        "run": "full" if params.scenes >= report.PREREGISTERED_SCENES else "smoke",
        "table": table,
        "comparison": comparison,
        "claims": report.claims(comparison),
        "design": report.design(report.PREREGISTERED_SCENES),
        "power": checks,
        "anytime": curves.to_dict(orient="records"),
        "paper": report.PAPER,
        "sweep_cpu_s": float(df[["setup_cpu_s", "init_cpu_s", "opt_cpu_s"]].sum().sum()),
    }
    seconds = time.perf_counter() - t0
    out_dir, reports_dir = Path(out_dir), Path(reports_dir)
    with atomic_dir(out_dir, "deploy") as tmp:
        table_pa = pa.Table.from_pandas(df, schema=schemas.DEPLOY_RESULTS, preserve_index=False)
        schemas.validate(table_pa, schemas.DEPLOY_RESULTS, "deploy results")
        pq.write_table(table_pa, tmp / "results.parquet")
        (tmp / "scenes.json").write_text(
            json.dumps([s.to_dict() for s in scenes], indent=1, allow_nan=False) + "\n"
        )
    reports_dir.mkdir(parents=True, exist_ok=True)
    with atomic_file(reports_dir / "robot.json") as tmp:
        tmp.write_text(json.dumps(stamped(result), indent=2, allow_nan=False) + "\n")
    headline = {  # `dvc metrics show`: each method's strict-success rate over every scene
        f"{m}_strict": round(float(g["strict_success"].mean()), 4)
        for m, g in df.groupby("method", sort=False)
    }
    with atomic_file(reports_dir / "robot_anytime.csv") as tmp:  # a DVC plot
        curves.round(4).to_csv(tmp, index=False)
    with atomic_file(reports_dir / "robot_anytime.png") as tmp:
        report.plot_anytime(curves, tmp)
    with atomic_file(reports_dir / "robot_metrics.json") as tmp:  # `dvc metrics show`
        tmp.write_text(json.dumps(headline, indent=1, allow_nan=False) + "\n")
    timings.write(reports_dir, "deploy", {**counts, "seconds": seconds})
    with atomic_file(reports_dir / "robot.md") as tmp:
        tmp.write_text(report.markdown(result) + footer())
    with atomic_file(reports_dir / "robot_success.png") as tmp:
        report.plot(result, tmp)
    if rrd:
        save_recording(rrd, scenes, records, params)
    return {**result, "sweep": counts, "seconds": seconds}


def save_recording(path, scenes: list[RobotScene], records: dict, params: DeployParams) -> None:
    """logs/deploy.rrd: the first `rerun_scenes` scenes of each condition, every method,
    replayed from their cached control sequences."""
    import numpy as np

    from pipeline.deploy import init, sto, view

    views = []
    for condition in params.conditions:
        for scene in [s for s in scenes if s.condition == condition][: params.rerun_scenes]:
            for m in params.methods:
                record = records[(scene.name, m)]
                problem, _ = init.start_problem(scene)
                run_ = sto.execute(
                    problem, np.asarray(record["points"]), np.asarray(record["steps"])
                )
                views.append(view.make_view(scene, problem.model, run_, record))
    view.save(path, views)
