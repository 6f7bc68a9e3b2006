"""The deploy stage: HLP, STO, the free corridor and the straight line on seeded robot
scenes, Tables II-III.

Every (scene, method, optimiser seed) is an independent task (`tasks.run_task`), run on Ray
(`parallel`) and cached as it finishes (`cache`): a killed sweep resumes, a larger one
reuses the smaller one's runs. The power checks' runs (`tasks.CHECKS`) are tasks too. Every
run's row goes into one records table (`runs.parquet`, its params, success-detection cases
and versions in its metadata), and the reports are a pure function of that table
(`report.build`), so `--report-only --records FILE` rewrites them from a committed file.
Outputs: <out>/runs.parquet and scenes.json, <reports>/robot.json, robot.md, robot_metrics.json,
robot_anytime.csv/.png, robot_success.png, logs/deploy.rrd.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import parallel, schemas, timings
from pipeline.atomic import atomic_dir, atomic_file, claims
from pipeline.deploy import cache, markdown, plots, power, report
from pipeline.deploy.scenes import RobotScene, make_scene
from pipeline.deploy.tasks import CHECKS, Shared, Task, run_task
from pipeline.errors import InputError
from pipeline.models import TrainedModels
from pipeline.paramfile import overrides, read
from pipeline.params import CONDITIONS, METHODS, OPTIMISED, DeployParams
from pipeline.provenance import versions

META_KEY = b"hlp.deploy"  # the records' Parquet metadata: params, detection cases, versions


def _models(folder: Path, mode: str, fold: int) -> dict:
    """The fold's model files as bytes, sent to every worker once, and their fingerprint;
    their cards checked here first (a damaged or misplaced fold is one line, not a worker's
    traceback)."""
    TrainedModels(folder, mode, fold)
    files = {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}
    return {"files": files, "fingerprint": cache.folder_fingerprint(folder)}


def task_seed(seed: int, condition: str, index: int, method: str, seed_index: int) -> tuple:
    """The optimiser's seed of one run: the sweep's seed, the scene's condition and index
    within it, the method and the seed index; the same whatever else the sweep runs, so a
    smaller sweep is a prefix of a larger one run for run."""
    return (seed, CONDITIONS.index(condition), index, METHODS.index(method), seed_index)


def plan_tasks(params: DeployParams, models: dict | None) -> list[Task]:
    """Every run of the sweep (condition by condition, scene by scene), then the power checks'
    runs on the first `power_scenes` Generalisation I scenes. The straight line and the checks
    run once (nothing random); an optimised method once per seed."""
    settings = {
        "mode": params.mode,
        "speed_fraction": params.speed_fraction,
        **params.optimiser.model_dump(),
    }
    code = {m: cache.code_fingerprint(m) for m in METHODS}
    fingerprint = models["fingerprint"] if models else None

    def task(scene: RobotScene, index: int, method: str, seed_index: int, check=None) -> Task:
        seed = task_seed(params.seed, scene.condition, index, method, seed_index)
        k = cache.key(
            scene.to_dict(),
            method if check is None else f"{method}:{check}",
            settings,
            fingerprint if method == "hlp" else None,
            code[method],
            seed,
        )
        return Task(scene.to_dict(), index, method, seed_index, seed, k, check)

    out = []
    for condition in params.conditions:
        for index in range(params.scenes):
            scene = make_scene(condition, params.seed, index)
            for s in range(params.seeds):
                out += [task(scene, index, m, s) for m in params.methods if m in OPTIMISED]
            if "line" in params.methods:
                out.append(task(scene, index, "line", 0))
    for index in range(params.power_scenes):
        scene = make_scene("generalisation_1", params.seed, index)
        out.append(task(scene, index, "line", 0, CHECKS[0]))
        if scene.corridor:
            out.append(task(scene, index, "corridor", 0, CHECKS[1]))
    return out


def sweep(
    tasks: list[Task], shared: Shared, params: DeployParams, cache_dir: Path, quiet: bool
) -> tuple[dict[str, dict], dict]:
    """Every task, from the cache where it can: ({key: record}, counts of cached and run)."""
    store = cache.ResultCache(cache_dir)
    store.sweep_temporaries()
    records, todo = {}, []
    for t in tasks:
        record = store.get(t.key)
        if record is None:
            todo.append(t)
        else:
            records[t.key] = record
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
        shared={"shared": shared},
    ):
        store.put(task.key, record)
        records[task.key] = record
    seconds = time.perf_counter() - t0
    return records, {
        "cached": cached,
        "ran": len(todo),
        "seconds": seconds,
        "runs_per_minute": 60 * len(todo) / seconds if todo and seconds > 0 else None,
    }


def records_table(rows: list[dict], meta: dict) -> pa.Table:
    """The runs' rows as the records table (schemas.DEPLOY_RUNS), validated, `meta` (params,
    detection cases, versions) in its Parquet metadata."""
    table = pa.Table.from_pylist(rows, schema=schemas.DEPLOY_RUNS)
    schemas.validate(table, schemas.DEPLOY_RUNS, "deploy runs")
    blob = json.dumps(meta, allow_nan=False).encode()  # in order: robot.json keeps it
    return table.replace_schema_metadata({**(table.schema.metadata or {}), META_KEY: blob})


def read_records(path: str | Path) -> tuple[pa.Table, dict]:
    """A records file written by `records_table`: (table, meta); InputError when it is not
    one."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"--records {path}: no such file (a deploy run's runs.parquet)")
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowInvalid) as exc:
        raise InputError(f"--records {path}: not a readable Parquet file: {exc}") from None
    blob = (table.schema.metadata or {}).get(META_KEY)
    if blob is None:
        raise InputError(
            f"--records {path}: no '{META_KEY.decode()}' metadata; not a deploy run's records"
        )
    schemas.validate(table, schemas.DEPLOY_RUNS, f"deploy runs {path}")
    return table, json.loads(blob)


def write_reports(table: pa.Table, meta: dict, reports_dir: Path) -> dict:
    """robot.json, robot.md, robot_metrics.json, robot_anytime.csv/.png and robot_success.png
    from the records alone."""
    result = report.build(table.to_pandas(), meta)
    if result["run"] == "smoke":  # tracked and rewritten by every `dvc repro`: no CPU figures
        timings.write(reports_dir, "deploy_cpu", {"sweep_cpu_s": result["sweep_cpu_s"]})
        result = report.without_cpu(result)
    reports_dir.mkdir(parents=True, exist_ok=True)
    with atomic_file(reports_dir / "robot.json") as tmp:
        tmp.write_text(json.dumps(result, indent=2, allow_nan=False) + "\n")
    with atomic_file(reports_dir / "robot_metrics.json") as tmp:  # `dvc metrics show`
        tmp.write_text(json.dumps(report.metrics(result), indent=1, allow_nan=False) + "\n")
    curves = report.anytime_table(result)
    with atomic_file(reports_dir / "robot_anytime.csv") as tmp:  # a DVC plot
        curves.to_csv(tmp, index=False)
    with atomic_file(reports_dir / "robot_anytime.png") as tmp:
        plots.plot_anytime(result, tmp)
    with atomic_file(reports_dir / "robot_success.png") as tmp:
        plots.plot(result, tmp)
    with atomic_file(reports_dir / "robot.md") as tmp:
        tmp.write_text(markdown.markdown(result))
    return result


@claims("deploy", out="out_dir", inputs=("models_dir",))
def run(
    models_dir: str | Path,
    out_dir: str | Path,
    reports_dir: str | Path,
    params: DeployParams,
    rrd: str | Path | None = None,
    quiet: bool = False,
    cache_dir: str | Path = "data/deploy_cache",
    records: str | Path | None = None,
) -> dict:
    """Run every task of `params`; write <out>/runs.parquet (and `records`, when given) and
    scenes.json, then the reports from the records."""
    t0 = time.perf_counter()
    cache.ResultCache(cache_dir)  # a cache or a cluster that cannot be used: refused now
    if params.workers > 0:
        parallel.check_ray_address(params.ray_address)
    fold = Path(models_dir) / params.mode / f"fold_{params.fold}"
    models = _models(fold, params.mode, params.fold) if "hlp" in params.methods else None
    tasks = plan_tasks(params, models)
    shared = Shared(params.optimiser, params.mode, models, params.threads, params.speed_fraction)
    found, counts = sweep(tasks, shared, params, Path(cache_dir), quiet)
    rows = [found[t.key]["row"] for t in tasks if found[t.key]["row"] is not None]
    meta = {
        "params": params.model_dump(mode="json"),
        "models": str(fold),
        "models_fingerprint": models["fingerprint"] if models else None,
        "detection": power.detection_cases(),
        "versions": versions(),
    }
    table = records_table(rows, meta)
    out_dir, reports_dir = Path(out_dir), Path(reports_dir)
    scenes = list({t.scene["name"]: t.scene for t in tasks if t.check is None}.values())
    with atomic_dir(out_dir, "deploy") as tmp:
        pq.write_table(table, tmp / "runs.parquet")
        (tmp / "scenes.json").write_text(json.dumps(scenes, indent=1, allow_nan=False) + "\n")
    if records:
        with atomic_file(Path(records)) as tmp:
            pq.write_table(table, tmp)
    result = write_reports(table, meta, reports_dir)
    seconds = time.perf_counter() - t0
    timings.write(reports_dir, "deploy", {**counts, "seconds": seconds})
    if rrd:
        chosen = [t for t in tasks if t.check is None and t.seed_index == 0]
        save_recording(rrd, chosen, found, params)
    return {**result, "sweep": counts, "seconds": seconds}


def report_only(records: str | Path, reports_dir: str | Path) -> dict:
    """The reports of a finished sweep, rewritten from its records file alone."""
    table, meta = read_records(records)
    return write_reports(table, meta, Path(reports_dir))


def save_recording(path, tasks: list[Task], records: dict, params: DeployParams) -> None:
    """logs/deploy.rrd: the first `rerun_scenes` scenes of each condition, every method (its
    first seed), replayed from their cached control sequences."""
    import numpy as np

    from pipeline.deploy import init, sto, view

    views = []
    for t in tasks:
        if t.index >= params.rerun_scenes:
            continue
        record = records[t.key]
        scene = RobotScene.from_dict(t.scene)
        problem, _ = init.start_problem(scene)
        run_ = sto.execute(problem, np.asarray(record["points"]), np.asarray(record["steps"]))
        views.append(view.make_view(scene, problem.model, run_, record))
    view.save(path, views)


def main(args) -> int:
    """`hlp` deploy: its options are declared in `pipeline/stages.py`."""
    if args.report_only:
        if not args.records:
            raise InputError("--report-only needs --records FILE (a deploy run's runs.parquet)")
        report = report_only(args.records, args.reports)
        print(f"deploy: reports of {args.records} written to {args.reports}", file=sys.stderr)
        return 0
    given = overrides(args, "workers", "scenes", "seeds", "ray_address")
    if args.conditions:
        given["conditions"] = tuple(args.conditions)
    params = read(DeployParams, args.params, given)
    report = run(
        args.models,
        args.out,
        args.reports,
        params,
        rrd=args.rrd,
        quiet=args.quiet,
        cache_dir=args.cache,
        records=args.records,
    )
    for condition, methods in report["table"].items():
        print(
            f"deploy [{condition}]: "
            + ", ".join(
                f"{m} clean {r['clean_success_rate']:.0%} (strict {r['strict_success_rate']:.0%},"
                f" success {r['success_rate']:.0%})"
                for m, r in methods.items()
            ),
            file=sys.stderr,
        )
    for name, check in report["power"].items():
        print(f"deploy power [{name}]: {check['summary']}", file=sys.stderr)
    sweep = report["sweep"]
    print(
        f"deploy: {sweep['ran']} runs, {sweep['cached']} from the cache; {report['seconds']:.1f} s",
        file=sys.stderr,
    )
    return 0
