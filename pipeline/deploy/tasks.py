"""One task of the deploy sweep: one method on one scene, start to verdict.

Methods: `hlp` (the trained planner's keypoints -> IK -> the optimiser), `sto` (the
straight line -> the same optimiser) and `line` (the straight line executed without
optimisation: the floor that shows how hard the scenes are). All start from the same state:
the robot at the IK solution of the scene's start pose. Planning time is split as the paper
does: init (the plan and its conversion, or the straight line) and optimisation. Every
returned control sequence is rolled out once more to read its outcome and contacts.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.core.modes import quirks
from pipeline.deploy import init, sto, world
from pipeline.deploy.scenes import RobotScene
from pipeline.params import METHODS

DISPLACED = 0.01  # m, an obstacle moved further than this counts as displaced
_MODELS: dict[str, object] = {}  # per worker process: fingerprint -> TrainedModels


@dataclasses.dataclass(frozen=True)
class Task:
    """One run: a scene (as data), a method, the optimiser's seed, its cache key."""

    scene: dict
    method: str
    seed: tuple[int, ...]
    key: str


def sto_params(settings: dict, threads: int) -> sto.StoParams:
    """The optimiser's parameters from a sweep's settings (deploy params)."""
    names = {"samples", "budget_steps", "noise", "patience", "wall_cap", "update"}
    return sto.StoParams(threads=threads, **{k: v for k, v in settings.items() if k in names})


def _models(blob: dict[str, bytes], fingerprint: str, mode: str):
    """The trained models from their files' bytes (sent to the worker once), loaded once per
    worker process."""
    if fingerprint not in _MODELS:
        from pipeline.train.adapter import TrainedModels

        with tempfile.TemporaryDirectory(prefix="hlp-models-") as tmp:
            for name, data in blob.items():
                (Path(tmp) / name).write_bytes(data)
            _MODELS[fingerprint] = TrainedModels(tmp, mode)  # loaded whole: the files can go
    return _MODELS[fingerprint]


def run_task(task: Task, settings: dict, models: dict | None = None, threads: int = 1) -> dict:
    """Run `task`; the record the sweep caches: the result row and the control sequence."""
    scene = RobotScene.from_dict(task.scene)
    c0 = time.process_time()
    problem, start = init.start_problem(scene)
    c1 = time.process_time()
    if task.method == "hlp":
        model = _models(models["files"], models["fingerprint"], settings["mode"])
        initial = init.hlp(problem, model, quirks(settings["mode"]))
    elif task.method in ("sto", "line"):
        initial = init.straight_line(problem)
    else:
        raise ValueError(f"method {task.method!r}; valid: {list(METHODS)}")
    init_cpu = time.process_time() - c1
    one_rollout = int(np.sum(initial.steps)) + problem.settle_steps
    if task.method == "line":
        points, history, iterations, rollouts, opt_s = initial.points, [], 0, 0, 0.0
        opt_cpu, steps, capped = 0.0, one_rollout, False
    else:
        result = sto.optimise(
            problem,
            initial.points,
            initial.steps,
            sto_params(settings, threads),
            np.random.default_rng(list(task.seed)),
        )
        points, history = result.points, result.cost_history
        iterations, rollouts, opt_s = result.iterations, result.rollouts, result.seconds
        opt_cpu, steps, capped = result.cpu_seconds, result.steps, result.capped
    run = sto.execute(problem, points, initial.steps, threads=threads)
    o = run.outcome
    # The line is judged on its one rollout; an optimised run's success is its optimiser's
    # (the returned sequence rolled out again gives the same verdict: MuJoCo is deterministic).
    to_success = steps if o.strict_success else None
    moved = np.linalg.norm(
        problem.object_positions(run.final_qpos)[:-1, :2]
        - problem.object_positions(problem.qpos0)[:-1, :2],
        axis=1,
    )
    row = {
        "condition": scene.condition,
        "scene": scene.name,
        "method": task.method,
        "objects": len(scene.obstacles),
        "corridor": scene.corridor,
        "corridor_width_m": scene.corridor_width,
        "success": o.success,
        "strict_success": o.strict_success,
        "init_s": initial.seconds,
        "opt_s": opt_s,
        "total_s": initial.seconds + opt_s,
        "init_cpu_s": init_cpu,
        "opt_cpu_s": opt_cpu,
        "setup_cpu_s": c1 - c0,
        "steps": steps,
        "steps_to_strict": to_success,
        "step_cpu_us": 1e6 * opt_cpu / steps if opt_cpu > 0 else None,
        "capped": capped,
        "iterations": iterations,
        "rollouts": rollouts,
        "segments": len(initial.steps),
        "duration_s": float(np.sum(initial.steps) * world.TIMESTEP),
        "start_ik_converged": start.converged,
        "ik_converged": initial.ik_converged,
        "cost_initial": history[0] if history else run.cost,
        "cost_final": run.cost,
        "error_horizontal_m": o.error_horizontal_m,
        "error_vertical_m": o.error_vertical_m,
        "dropped": o.dropped,
        "boundary": o.boundary,
        "toppled": o.toppled,
        "target_toppled": o.target_toppled,
        "intruders": o.intruders,
        "near_hand": o.near_hand,
        "displaced": int((moved > DISPLACED).sum()),
        "displacement_max_m": float(moved.max()) if len(moved) else 0.0,
        "contact_steps": run.contact_steps,
        "obstacles_touched": int(run.touched.sum()),
        "max_force_n": run.max_force,
        "table_steps": run.table_steps,
        "plan": " > ".join(initial.labels),
    }
    row = {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in row.items()}
    return {
        "row": row,
        "points": np.asarray(points).tolist(),
        "steps": np.asarray(initial.steps).tolist(),
        "waypoints": np.asarray(initial.waypoints).tolist(),
        "labels": initial.labels,
        "cost_history": [float(c) if np.isfinite(c) else None for c in history],
    }
