"""One task of the deploy sweep: one method on one scene with one optimiser seed, start to
verdict.

Methods (params.METHODS): `hlp` (the trained planner's keypoints -> IK -> the optimiser),
`sto` (the straight line -> the same optimiser), `corridor` (the scene's free corridor, or
the straight line where there is none -> the same optimiser) and `line` (the straight line
executed without optimisation: the floor that shows how hard the scenes are). All start
from the same state: the robot at the IK solution of the scene's start pose. A power check
(`check`) runs a sequence without optimisation on a changed scene: `immovable_line` (the
line, the obstacles on it immovable) or `free_corridor` (the corridor's sequence as it is).

The verdicts are the kept sequence's (`sto.optimise`), rolled out once more to read its
contacts; its history (steps, cost, verdicts after every iteration) gives the anytime
curves. Planning effort is counted in simulation steps (deterministic); CPU seconds are
recorded beside them (init: the plan and its conversion, or the line; opt: the optimiser).
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.core.modes import quirks
from pipeline.deploy import init, power, sto, world
from pipeline.deploy.outcome import CLEAN, STRICT, SUCCESS
from pipeline.deploy.scenes import RobotScene
from pipeline.params import OPTIMISED, OptimiserParams

DISPLACED = 0.01  # m, an obstacle moved further than this counts as displaced
CHECKS = ("immovable_line", "free_corridor")
_MODELS: dict[str, object] = {}  # per worker process: fingerprint -> TrainedModels


@dataclasses.dataclass(frozen=True)
class Task:
    """One run: a scene (as data) and its index in its condition, a method, the optimiser's
    seed index and seed, the power check it belongs to (None: the sweep), its cache key."""

    scene: dict
    index: int
    method: str
    seed_index: int
    seed: tuple[int, ...]
    key: str
    check: str | None = None


@dataclasses.dataclass(frozen=True)
class Shared:
    """What every task of a sweep shares: the optimiser's settings, the planner's mode, the
    models' files (for HLP), the rollout threads a run and the initial sequences' share of
    the joints' velocity limits (init.SPEED_FRACTION)."""

    optimiser: OptimiserParams
    mode: str
    models: dict | None
    threads: int = 1
    speed_fraction: float = init.SPEED_FRACTION


def _models(blob: dict[str, bytes], fingerprint: str, mode: str):
    """The trained models from their files' bytes (sent to the worker once), loaded once per
    worker process."""
    if fingerprint not in _MODELS:
        from pipeline.models import TrainedModels

        with tempfile.TemporaryDirectory(prefix="hlp-models-") as tmp:
            for name, data in blob.items():
                (Path(tmp) / name).write_bytes(data)
            _MODELS[fingerprint] = TrainedModels(tmp, mode)  # loaded whole: the files can go
    return _MODELS[fingerprint]


def _initial(task: Task, problem, shared: Shared) -> init.Initial | None:
    fraction = shared.speed_fraction
    if task.check == "free_corridor":
        return init.free_corridor(problem, fraction)
    if task.method == "hlp":
        model = _models(shared.models["files"], shared.models["fingerprint"], shared.mode)
        return init.hlp(problem, model, quirks(shared.mode), fraction)
    if task.method == "corridor":
        return init.corridor_or_line(problem, fraction)
    return init.straight_line(problem, speed_fraction=fraction)


def _first(history_steps: list[int], history_flags: list[int], bit: int) -> int | None:
    """Steps simulated when the kept sequence first had verdict `bit` (None: never)."""
    return next((s for s, f in zip(history_steps, history_flags, strict=True) if f & bit), None)


def run_task(task: Task, shared: Shared) -> dict:
    """Run `task`; the record the sweep caches: the result row and the control sequence."""
    scene = RobotScene.from_dict(task.scene)
    if task.check == "immovable_line":
        scene = power.immovable(scene, power.on_line(scene))
    c0 = time.process_time()
    problem, start = init.start_problem(scene)
    c1 = time.process_time()
    initial = _initial(task, problem, shared)
    init_cpu = time.process_time() - c1
    if initial is None:  # a corridor check on a scene without a corridor: nothing to run
        return {"row": None}
    one_rollout = int(np.sum(initial.steps)) + problem.settle_steps
    optimised = task.method in OPTIMISED and task.check is None
    if optimised:
        result = sto.optimise(
            problem,
            initial.points,
            initial.steps,
            shared.optimiser,
            np.random.default_rng(list(task.seed)),
            threads=shared.threads,
        )
        points, opt_cpu = result.points, result.cpu_seconds
        iterations, rollouts, stop = result.iterations, result.rollouts, result.stop
    else:
        points, opt_cpu, iterations, rollouts, stop = initial.points, 0.0, 0, 1, "none"
    run = sto.execute(problem, points, initial.steps, threads=shared.threads)
    o = run.outcome
    if optimised:  # the kept sequence rolled out again: MuJoCo gives the same verdict
        history = (result.history_steps, result.history_cost, result.history_flags)
    else:
        history = ([one_rollout], [run.cost], [o.flags])
    moved = np.linalg.norm(
        problem.object_positions(run.final_qpos)[:-1, :2]
        - problem.object_positions(problem.qpos0)[:-1, :2],
        axis=1,
    )
    row = {
        "condition": scene.condition,
        "scene": task.index,
        "scene_name": scene.name,
        "method": task.method,
        "seed": task.seed_index,
        "check": task.check,
        "objects": len(scene.obstacles),
        "corridor": scene.corridor,
        "corridor_width_m": scene.corridor_width,
        "success": o.success,
        "strict_success": o.strict_success,
        "clean_success": o.clean_success,
        "steps": history[0][-1],
        "steps_to_success": _first(history[0], history[2], SUCCESS),
        "steps_to_strict": _first(history[0], history[2], STRICT),
        "steps_to_clean": _first(history[0], history[2], CLEAN),
        "iterations": iterations,
        "rollouts": rollouts,
        "stop": stop,
        "init_cpu_s": init_cpu,
        "opt_cpu_s": opt_cpu,
        "cpu_s": init_cpu + opt_cpu,
        "setup_cpu_s": c1 - c0,
        "segments": len(initial.steps),
        "duration_s": float(np.sum(initial.steps) * world.TIMESTEP),
        "start_ik_converged": start.converged,
        "ik_converged": initial.ik_converged,
        "cost_initial": history[1][0],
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
        "fixed_steps": run.fixed_steps,
        "plan": " > ".join(initial.labels),
        "history_steps": [int(s) for s in history[0]],
        "history_cost": [float(c) for c in history[1]],
        "history_flags": [int(f) for f in history[2]],
    }
    row = {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in row.items()}
    row["history_cost"] = [c if np.isfinite(c) else None for c in row["history_cost"]]
    return {
        "row": row,
        "points": np.asarray(points).tolist(),
        "steps": np.asarray(initial.steps).tolist(),
        "waypoints": np.asarray(initial.waypoints).tolist(),
        "labels": initial.labels,
    }
