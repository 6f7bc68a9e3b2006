"""Physics-based stochastic trajectory optimisation (STO) of the mobile Jaco's controls.

After Agboh and Dogar (WAFR 2018, Humanoids 2018) as summarised in sto-notes.md: the control
sequence is piecewise constant over a few control points (velocities of the base x, y, yaw
and the six arm joints; fingers held open). Each iteration samples K noisy sequences around
the current one, rolls them all out in MuJoCo (`mujoco.rollout`, threads on both cores),
scores them and keeps the cheapest (greedy; the current sequence is one of the candidates,
so the cost never rises). It stops on success, after `iterations`, at `time_limit`, or after
`patience` iterations without improvement.

Cost of a rollout: distance of the gripper's pinch site to the target at the end (and 0.1 of
it averaged over the trajectory), disturbance of the obstacles (planar displacement), a large
constant per object dropped off the table, and control effort.
"""

from __future__ import annotations

import dataclasses
import time

import mujoco
import numpy as np
from mujoco import rollout

from pipeline.deploy import world
from pipeline.deploy.scenes import RobotScene

PREGRASP_RADIUS = 0.04  # m, horizontal distance pinch site to target axis
PREGRASP_HEIGHT = 0.05  # m, vertical distance pinch site to target centre
DROP_MARGIN = 0.05  # m below the table top
DROP_COST = 100.0


@dataclasses.dataclass(frozen=True)
class StoParams:
    """Attributes: control points, their duration [s], samples per iteration, iterations,
    noise (fraction of each actuator's control range), stop rules, cost weights."""

    control_points: int = 6
    point_duration: float = 0.25
    samples: int = 16
    iterations: int = 30
    noise: float = 0.3
    patience: int = 8
    time_limit: float = 60.0
    w_disturbance: float = 5.0
    w_effort: float = 0.01
    threads: int = 2


@dataclasses.dataclass(frozen=True)
class StoResult:
    points: np.ndarray  # (control_points, 9) the best control sequence
    cost_history: list[float]  # best cost after each iteration (index 0: the initial one)
    success: bool
    iterations: int
    seconds: float


class Problem:
    """A scene's model, its start state and what the cost reads from a state."""

    def __init__(self, scene: RobotScene, phys=None):
        self.scene = scene
        self.phys = phys or world.physics(scene)
        self.model = self.phys.model.ptr
        self.data = self.phys.data.ptr
        m = self.model
        self.robot_act = np.array(
            [
                mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                for n in (*(f"{j}_vel" for j in world.BASE_JOINTS), *world.ARM_JOINTS)
            ]
        )
        self.ctrl_lo = m.actuator_ctrlrange[self.robot_act, 0]
        self.ctrl_hi = m.actuator_ctrlrange[self.robot_act, 1]
        names = [o.name for o in scene.obstacles]
        self.obstacle_qadr = np.array(
            [
                m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{n}_free")]
                for n in names
            ],
            dtype=int,
        )
        self.target_qadr = m.jnt_qposadr[
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "target_free")
        ]
        self.site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, world.EE_SITE)
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state0 = np.zeros(mujoco.mj_stateSize(m, self.spec))
        mujoco.mj_getState(m, self.data, self.state0, self.spec)
        self.scratch = mujoco.MjData(m)

    def qpos(self, states: np.ndarray) -> np.ndarray:
        """qpos from full-physics states (..., nstate): time is first, then qpos."""
        return states[..., 1 : 1 + self.model.nq]

    def pinch(self, qpos: np.ndarray) -> np.ndarray:
        """Pinch-site positions (n, 3) of qpos rows (n, nq), by forward kinematics."""
        out = np.zeros((len(qpos), 3))
        for k, q in enumerate(qpos):
            self.scratch.qpos[:] = q
            mujoco.mj_kinematics(self.model, self.scratch)
            out[k] = self.scratch.site_xpos[self.site]
        return out

    def controls(self, points: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """(K, points, 9) robot velocities, held for `steps` (points,) simulation steps each
        -> (K, nstep, nu) controls (fingers at 0)."""
        points = np.clip(points, self.ctrl_lo, self.ctrl_hi)
        ctrl = np.zeros((len(points), int(np.sum(steps)), self.model.nu))
        ctrl[:, :, self.robot_act] = np.repeat(points, steps, axis=1)
        return ctrl

    def target_error(self, pinch: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(horizontal, vertical) distance of pinch sites to target centres (n, 2)."""
        d = pinch - target
        return np.column_stack([np.hypot(d[:, 0], d[:, 1]), np.abs(d[:, 2])])

    def success(self, final_qpos: np.ndarray) -> bool:
        """Target in the pre-grasp region and no object off the table (final state)."""
        q = final_qpos[None, :]
        err = self.target_error(self.pinch(q), q[:, self.target_qadr : self.target_qadr + 3])
        return bool(
            err[0, 0] <= PREGRASP_RADIUS and err[0, 1] <= PREGRASP_HEIGHT and not self.dropped(q)[0]
        )

    def dropped(self, qpos: np.ndarray) -> np.ndarray:
        """Objects fallen off or below the table per qpos row, (n,) counts."""
        adr = np.concatenate([self.obstacle_qadr, [self.target_qadr]])
        xyz = qpos[:, adr[:, None] + np.arange(3)[None, :]]  # (n, objects, 3)
        s = self.scene
        off = (
            (xyz[..., 2] < s.table_height - DROP_MARGIN)
            | (np.abs(xyz[..., 0]) > s.table_width / 2)
            | (xyz[..., 1] < 0)
            | (xyz[..., 1] > s.table_depth)
        )
        return off.sum(axis=1)


def uniform_steps(params: StoParams) -> np.ndarray:
    """Simulation steps of each control point when all last `point_duration`."""
    return np.full(params.control_points, round(params.point_duration / world.TIMESTEP))


def rollout_costs(
    problem: Problem, points: np.ndarray, steps: np.ndarray, params: StoParams, runner
) -> tuple:
    """Costs (K,) of control sequences (K, points, 9) and their final qpos (K, nq)."""
    ctrl = problem.controls(points, steps)
    k = len(points)
    states, _ = runner.rollout(
        problem.model,
        [mujoco.MjData(problem.model) for _ in range(params.threads)],
        np.tile(problem.state0, (k, 1)),
        ctrl,
    )
    if not np.isfinite(states).all():
        bad = ~np.isfinite(states).all(axis=(1, 2))
        states = np.where(bad[:, None, None], problem.state0, states)
    else:
        bad = np.zeros(k, bool)
    qpos = problem.qpos(states)
    final = qpos[:, -1]
    target = final[:, problem.target_qadr : problem.target_qadr + 3]
    err = problem.target_error(problem.pinch(final), target)
    mid = qpos[:, np.cumsum(steps) - 1]  # the state at the end of every control point
    mid_err = problem.target_error(
        problem.pinch(mid.reshape(-1, problem.model.nq)),
        mid.reshape(-1, problem.model.nq)[:, problem.target_qadr : problem.target_qadr + 3],
    )
    q0 = problem.qpos(problem.state0[None, :])[0]
    moved = (
        np.array(
            [np.hypot(*(final[:, a : a + 2] - q0[a : a + 2]).T) for a in problem.obstacle_qadr]
        ).T.sum(axis=1)
        if len(problem.obstacle_qadr)
        else np.zeros(k)
    )
    cost = (
        err[:, 0]
        + err[:, 1]
        + 0.1 * (mid_err[:, 0] + mid_err[:, 1]).reshape(k, -1).mean(axis=1)
        + params.w_disturbance * moved
        + DROP_COST * problem.dropped(final)
        + params.w_effort * np.sum(points**2, axis=(1, 2))
    )
    cost[bad] = np.inf
    return cost, final


def optimise(
    problem: Problem,
    init_points: np.ndarray,
    params: StoParams,
    rng: np.random.Generator,
    steps: np.ndarray | None = None,
) -> StoResult:
    """Greedy sampling optimisation from `init_points` (points, 9), each held for `steps`
    simulation steps (default: `point_duration` each)."""
    steps = uniform_steps(params) if steps is None else np.asarray(steps)
    t0 = time.perf_counter()
    runner = rollout.Rollout(nthread=params.threads)
    scale = params.noise * (problem.ctrl_hi - problem.ctrl_lo) / 2
    best = np.clip(np.asarray(init_points, float), problem.ctrl_lo, problem.ctrl_hi)
    cost, final = rollout_costs(problem, best[None], steps, params, runner)
    best_cost, best_final = float(cost[0]), final[0]
    history = [best_cost]
    stale, it = 0, 0
    success = problem.success(best_final)
    while (
        not success
        and it < params.iterations
        and stale < params.patience
        and time.perf_counter() - t0 < params.time_limit
    ):
        it += 1
        noise = rng.normal(size=(params.samples - 1, *best.shape)) * scale
        candidates = np.concatenate([best[None], best[None] + noise])
        cost, final = rollout_costs(problem, candidates, steps, params, runner)
        k = int(np.argmin(cost))
        if cost[k] < best_cost:
            best, best_cost, best_final = candidates[k], float(cost[k]), final[k]
            stale = 0
        else:
            stale += 1
        history.append(best_cost)
        success = problem.success(best_final)
    return StoResult(best, history, success, it, time.perf_counter() - t0)
