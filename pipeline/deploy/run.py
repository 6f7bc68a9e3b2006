"""The deploy stage: both methods on seeded robot scenes, Tables II and III.

For every scene of every condition, HLP (the trained planner's keypoints -> IK -> the
optimiser) and STO (a straight line -> the same optimiser) start from the same state: the
robot at the IK solution of the scene's start pose. Planning time is split as the paper does:
init (the plan and its conversion, or the straight line) and optimisation. Every finished
control sequence is stepped once more to record the final state's success, the objects
displaced and dropped and the arm's contacts with obstacles.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from pipeline import schemas
from pipeline.atomic import atomic_dir, atomic_file
from pipeline.core.modes import quirks
from pipeline.deploy import init, scenes, sto, world
from pipeline.params import CONDITIONS, DeployParams

METHODS = ("hlp", "sto")
DISPLACED = 0.01  # m, an obstacle moved further than this counts as displaced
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


def make_scene(condition: str, seed: int, index: int) -> scenes.RobotScene:
    """Scene `index` of a condition; its own generator, so subsets are prefixes."""
    rng = np.random.default_rng([seed, CONDITIONS.index(condition), index])
    if condition == "generalisation_1":
        return scenes.generalisation_one(rng, index)
    return scenes.generalisation_two(rng, index, int(condition.rsplit("_", 1)[1]))


def sto_params(p: DeployParams) -> sto.StoParams:
    return sto.StoParams(
        samples=p.samples,
        iterations=p.iterations,
        patience=p.patience,
        time_limit=p.time_limit,
        noise=p.noise,
    )


def run_trial(scene: scenes.RobotScene, method: str, models, params: DeployParams, index: int):
    """One method on one scene -> (result row, replay, initial sequence, problem)."""
    problem, start = init.start_problem(scene)
    if method == "hlp":
        initial = init.hlp(problem, models, quirks(params.mode))
    else:
        initial = init.straight_line(problem)
    rng = np.random.default_rng(
        [params.seed, CONDITIONS.index(scene.condition), index, METHODS.index(method)]
    )
    result = sto.optimise(problem, initial.points, sto_params(params), rng, initial.steps)
    rep = sto.replay(problem, result.points, initial.steps)
    final = rep.final_qpos
    target = final[problem.target_qadr : problem.target_qadr + 3]
    err = problem.target_error(problem.pinch(final[None]), target[None])[0]
    moved = problem.displacement(final)[0]
    row = {
        "condition": scene.condition,
        "scene": scene.name,
        "method": method,
        "objects": len(scene.obstacles),
        "success": problem.success(final),
        "optimiser_success": result.success,
        "grasp_blocked": problem.grasp_blocked(final),
        "init_s": initial.seconds,
        "opt_s": result.seconds,
        "total_s": initial.seconds + result.seconds,
        "iterations": result.iterations,
        "segments": len(initial.steps),
        "duration_s": float(np.sum(initial.steps) * world.TIMESTEP),
        "start_ik_converged": start.converged,
        "ik_converged": initial.ik_converged,
        "cost_initial": result.cost_history[0],
        "cost_final": result.cost_history[-1],
        "error_horizontal_m": float(err[0]),
        "error_vertical_m": float(err[1]),
        "dropped": int(problem.dropped(final[None])[0]),
        "displaced": int((moved > DISPLACED).sum()),
        "toppled": problem.toppled(final),
        "displacement_max_m": float(moved.max()) if len(moved) else 0.0,
        "arm_contact_steps": rep.contact_steps,
        "obstacles_touched": int(rep.obstacles_touched.sum()),
        "plan": " > ".join(initial.labels),
    }
    return row, rep, initial, problem


def summarise(df: pd.DataFrame) -> dict:
    """robot.json's table: per condition and method, success rate and the mean times over
    successful scenes (null where none succeeded)."""
    out = {}
    for (condition, method), g in df.groupby(["condition", "method"], sort=False):
        ok = g[g["success"]]
        out.setdefault(condition, {})[method] = {
            "scenes": len(g),
            "successes": len(ok),
            "success_rate": float(len(ok) / len(g)),
            "success_clear_rate": float((~ok["grasp_blocked"]).sum() / len(g)),
            **{k: float(ok[k].mean()) if len(ok) else None for k in ("init_s", "opt_s", "total_s")},
            "displaced_mean": float(g["displaced"].mean()),
            "dropped_scenes": int((g["dropped"] > 0).sum()),
            "toppled_scenes": int((g["toppled"] > 0).sum()),
            "arm_contact_scenes": int((g["arm_contact_steps"] > 0).sum()),
        }
    return out


def run(
    models_dir: str | Path,
    out_dir: str | Path,
    reports_dir: str | Path,
    params: DeployParams,
    rrd: str | Path | None = None,
    quiet: bool = False,
) -> dict:
    """Run every scene of `params`; write results.parquet, scenes.json, robot.json/.md."""
    from pipeline.train.adapter import TrainedModels

    models = TrainedModels(Path(models_dir) / params.mode / f"fold_{params.fold}")
    t0 = time.perf_counter()
    rows, drawn, made = [], [], []
    jobs = [(c, i) for c in params.conditions for i in range(params.scenes)]
    for condition, index in tqdm(jobs, desc="deploy", disable=quiet):
        scene = make_scene(condition, params.seed, index)
        made.append(scene.to_dict())
        for method in METHODS:
            row, rep, initial, problem = run_trial(scene, method, models, params, index)
            rows.append(row)
            if index < params.rerun_scenes:
                drawn.append((scene, method, rep, initial, problem.model, row))
    df = pd.DataFrame(rows)
    report = {
        "params": {**vars(params), "conditions": list(params.conditions)},
        "models": str(Path(models_dir) / params.mode / f"fold_{params.fold}"),
        "success_definition": (
            f"final state: target centre within {sto.PREGRASP_RADIUS} m horizontally and "
            f"{sto.PREGRASP_HEIGHT} m vertically of the gripper's pinch site, and no object "
            "off the table"
        ),
        "table": summarise(df),
        "paper": PAPER,
        "seconds": time.perf_counter() - t0,
    }
    out_dir = Path(out_dir)
    with atomic_dir(out_dir) as tmp:
        table = pa.Table.from_pandas(df, schema=schemas.DEPLOY_RESULTS, preserve_index=False)
        schemas.validate(table, schemas.DEPLOY_RESULTS, "deploy results")
        pq.write_table(table, tmp / "results.parquet")
        (tmp / "scenes.json").write_text(json.dumps(made, indent=1) + "\n")
    reports_dir = Path(reports_dir)
    reports_dir.mkdir(parents=True, exist_ok=True)
    with atomic_file(reports_dir / "robot.json") as tmp:
        tmp.write_text(json.dumps(report, indent=2) + "\n")
    with atomic_file(reports_dir / "robot.md") as tmp:
        tmp.write_text(robot_markdown(report))
    if rrd:
        from pipeline import rerun_io

        rerun_io.save_deploy(rrd, [deploy_view(*d) for d in drawn])
    return report


def deploy_view(scene, method, rep, initial, model, row):
    """What logs/deploy.rrd draws of one run (rerun_io.DeployView)."""
    import mujoco

    from pipeline import rerun_io

    def body(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

    chain = ["base", *(f"jaco_arm/b_{k}" for k in range(1, 7)), "jaco_arm/jaco_hand/hand"]
    fingers = [f"jaco_arm/jaco_hand/b_finger_tip_{k}" for k in range(1, 4)]
    objects = [o.name for o in scene.obstacles] + ["target"]
    chain_xyz = rep.xpos[:, [body(n) for n in chain]]
    chain_xyz[:, 0, 2] = world.BASE_HEIGHT  # the base body sits on the floor: draw its top
    return rerun_io.DeployView(
        name=f"{scene.name}_{method}",
        scene=scene,
        time=rep.time,
        arm=chain_xyz,
        fingers=rep.xpos[:, [body(n) for n in fingers]],
        objects={n: (rep.xpos[:, body(n)], rep.xquat[:, body(n)]) for n in objects},
        waypoints=initial.waypoints,
        labels=initial.labels,
        base_radius=world.BASE_RADIUS,
        info=(
            f"{scene.name} ({scene.condition}), {method.upper()}: "
            f"{'success' if row['success'] else 'failure'}\n"
            f"plan: {row['plan']}\n"
            f"init {row['init_s']:.2f} s + opt {row['opt_s']:.2f} s "
            f"({row['iterations']} iterations)\n"
            f"objects displaced {row['displaced']}, dropped {row['dropped']}, "
            f"arm-obstacle contact steps {row['arm_contact_steps']}"
        ),
    )


def _cell(v, pct=False) -> str:
    if v is None:
        return "–"
    return f"{100 * v:.0f}%" if pct else f"{v:.2f}"


def robot_markdown(report: dict) -> str:
    """Tables II and III as measured, the paper's values beside."""
    t, paper = report["table"], report["paper"]
    lines = [
        "# Robot experiments (Tables II and III)",
        "",
        "Generated by `hlp deploy`; mean over successful scenes; the paper's values in brackets.",
        f"Success: {report['success_definition']}.",
        "",
    ]
    if "generalisation_1" in t:
        lines += [
            "## Table II: Generalisation I",
            "",
            "| method | scenes | success | init [s] | opt [s] | total [s] |",
            "|---|---|---|---|---|---|",
        ]
        for m in METHODS:
            r, p = t["generalisation_1"].get(m), paper["generalisation_1"][m]
            if r is None:
                continue
            lines.append(
                f"| {m.upper()} | {r['scenes']} | {_cell(r['success_rate'], True)} "
                f"({_cell(p['success'], True)}) | {_cell(r['init_s'])} ({_cell(p['init_s'])}) | "
                f"{_cell(r['opt_s'])} ({_cell(p['opt_s'])}) | "
                f"{_cell(r['total_s'])} ({_cell(p['total_s'])}) |"
            )
        lines.append("")
    gen2 = [c for c in CONDITIONS[1:] if c in t]
    if gen2:
        lines += [
            "## Table III: Generalisation II",
            "",
            "| objects | method | scenes | success | init [s] | opt [s] | total [s] |",
            "|---|---|---|---|---|---|---|",
        ]
        for c in gen2:
            for m in METHODS:
                r, p = t[c].get(m), paper[c][m]
                if r is None:
                    continue
                lines.append(
                    f"| {c.rsplit('_', 1)[1]} | {m.upper()} | {r['scenes']} | "
                    f"{_cell(r['success_rate'], True)} ({_cell(p['success'], True)}) | "
                    f"{_cell(r['init_s'])} ({_cell(p.get('init_s'))}) | {_cell(r['opt_s'])} | "
                    f"{_cell(r['total_s'])} ({_cell(p['total_s'])}) |"
                )
        lines.append("")
    lines += [
        "## Beyond the paper's measure (all scenes)",
        "",
        "Success with a clear grasp: a success with no obstacle within 1 cm of the segment "
        "from the pinch site to the target's axis.",
        "",
        "| condition | method | success with a clear grasp | objects displaced (mean) | "
        "scenes with a drop | scenes with a toppled obstacle | scenes with arm-obstacle contact |",
        "|---|---|---|---|---|---|---|",
    ]
    for c, ms in t.items():
        for m, r in ms.items():
            lines.append(
                f"| {c} | {m.upper()} | {_cell(r['success_clear_rate'], True)} | "
                f"{r['displaced_mean']:.2f} | {r['dropped_scenes']} | {r['toppled_scenes']} | "
                f"{r['arm_contact_scenes']} |"
            )
    return "\n".join(lines) + "\n"
