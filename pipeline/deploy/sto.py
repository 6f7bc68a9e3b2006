"""Physics-based stochastic trajectory optimisation (STO) of the mobile Jaco's controls.

After Agboh and Dogar (WAFR 2018, Humanoids 2018) as summarised in sto-notes.md: the control
sequence is piecewise constant over a few control points (velocities of the base x, y, yaw
and the six arm joints; fingers held open). Each iteration samples K noisy sequences around
the current one, rolls them all out in MuJoCo (`mujoco.rollout`, threads on both cores),
scores them and keeps the cheapest if it beats the current one (greedy, so the cost never
rises). The noise's step size adapts: it shrinks after an iteration without improvement and
grows back after one with. It stops on success (of any rollout), after `iterations`, at
`time_limit`, or after `patience` iterations without improvement.

Cost of a rollout, all read from its final state: distance of the gripper's pinch site to
the pre-grasp point (the target's axis at grasp height), a steep penalty for every metre the
target lies outside the pre-grasp region, disturbance of the obstacles (planar displacement,
and height change: tipping), a large constant per object dropped off the table, and control
effort.
"""

from __future__ import annotations

import dataclasses
import time

import mujoco
import numpy as np
from mujoco import rollout

from pipeline.deploy import ik, world
from pipeline.deploy.scenes import GRASP_HEIGHT, TARGET_HEIGHT, RobotScene

PREGRASP_RADIUS = 0.04  # m, horizontal distance pinch site to target axis
PREGRASP_HEIGHT = 0.05  # m, vertical distance pinch site to target centre
DROP_MARGIN = 0.05  # m below the table top
GRASP_OFFSET = GRASP_HEIGHT - TARGET_HEIGHT / 2  # m, the pre-grasp point above the target centre
DROP_COST = 100.0
SETTLE = 0.2  # s of zero velocity after the last control point, before the final state


@dataclasses.dataclass(frozen=True)
class StoParams:
    """Attributes: control points and their duration [s] (for sequences of uniform points),
    samples per iteration, iterations, noise (fraction of each actuator's half range, for a
    point of `point_duration`), the step size's grow and shrink factors and floor, stop
    rules, cost weights."""

    control_points: int = 6
    point_duration: float = 0.25
    samples: int = 16
    iterations: int = 30
    noise: float = 0.3
    grow: float = 1.25
    shrink: float = 0.7
    min_step: float = 0.1
    patience: int = 8
    time_limit: float = 60.0
    w_goal: float = 10.0
    w_region: float = 50.0
    w_disturbance: float = 0.5
    w_height: float = 5.0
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
        self.robot_qadr, _ = ik.robot_qpos_indices(m)
        base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
        self.robot_geom = m.body_rootid[m.geom_bodyid] == base
        obstacle_bodies = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in names]
        # geom -> obstacle index (-1: not an obstacle)
        self.obstacle_of_geom = np.full(m.ngeom, -1)
        for k, b in enumerate(obstacle_bodies):
            self.obstacle_of_geom[m.geom_bodyid == b] = k
        self.qpos0 = self.qpos(self.state0).copy()
        self.robot_q0 = self.qpos0[self.robot_qadr]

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
        settle = round(SETTLE / world.TIMESTEP)
        ctrl = np.zeros((len(points), int(np.sum(steps)) + settle, self.model.nu))
        ctrl[:, : ctrl.shape[1] - settle, self.robot_act] = np.repeat(points, steps, axis=1)
        return ctrl

    def target_error(self, pinch: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(horizontal, vertical) distance of pinch sites to target centres (n, 2)."""
        d = pinch - target
        return np.column_stack([np.hypot(d[:, 0], d[:, 1]), np.abs(d[:, 2])])

    def successes(self, final_qpos: np.ndarray, pinch: np.ndarray | None = None) -> np.ndarray:
        """(n,) bool per final qpos row (n, nq): the target in the pre-grasp region and no
        object off the table. `pinch`: the rows' pinch sites (n, 3), if already known."""
        q = np.atleast_2d(final_qpos)
        pinch = self.pinch(q) if pinch is None else pinch
        err = self.target_error(pinch, q[:, self.target_qadr : self.target_qadr + 3])
        return (
            (err[:, 0] <= PREGRASP_RADIUS) & (err[:, 1] <= PREGRASP_HEIGHT) & (self.dropped(q) == 0)
        )

    def success(self, final_qpos: np.ndarray) -> bool:
        """`successes` of one final state (nq,)."""
        return bool(self.successes(final_qpos)[0])

    def grasp_blocked(self, final_qpos: np.ndarray, margin: float = 0.01) -> bool:
        """Whether an obstacle's footprint (its box, or the square around a cylinder, at its
        final planar pose) comes within `margin` [m] of the horizontal segment from the pinch
        site to the target's axis: something between the fingers besides the target."""
        q = np.asarray(final_qpos)
        pinch = self.pinch(q[None])[0, :2]
        target = q[self.target_qadr : self.target_qadr + 2]
        probe = pinch + np.linspace(0, 1, 6)[:, None] * (target - pinch)  # (6, 2)
        for o, a in zip(self.scene.obstacles, self.obstacle_qadr, strict=True):
            w, x, y, z = q[a + 3 : a + 7]
            yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            c, s = np.cos(yaw), np.sin(yaw)
            d = probe - q[a : a + 2]
            local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
            if np.any((np.abs(local) <= np.array([o.width, o.depth]) / 2 + margin).all(axis=1)):
                return True
        return False

    def toppled(self, final_qpos: np.ndarray, tilt: float = np.pi / 4) -> int:
        """Obstacles whose vertical axis leans more than `tilt` [rad] at the end."""
        q = np.asarray(final_qpos)
        quat = q[self.obstacle_qadr[:, None] + np.arange(3, 7)[None, :]]  # (obstacles, 4)
        up_z = 1 - 2 * (quat[:, 1] ** 2 + quat[:, 2] ** 2)  # world z of the body's z axis
        return int((up_z < np.cos(tilt)).sum())

    def height_change(self, qpos: np.ndarray) -> np.ndarray:
        """|change of height| [m] of every obstacle's centre from the start state (tipping
        or lifting), (n, obstacles)."""
        z = self.obstacle_qadr + 2
        return np.abs(np.atleast_2d(qpos)[:, z] - self.qpos0[z])

    def displacement(self, qpos: np.ndarray) -> np.ndarray:
        """Planar displacement [m] of every obstacle from the start state, (n, obstacles)."""
        adr = self.obstacle_qadr[:, None] + np.arange(2)[None, :]  # (obstacles, 2)
        return np.linalg.norm(np.atleast_2d(qpos)[:, adr] - self.qpos0[adr], axis=-1)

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
    """Costs (K,) of control sequences (K, points, 9), their final qpos (K, nq) and
    whether each succeeded (K,)."""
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
    pinch = problem.pinch(final)
    err = problem.target_error(pinch, target + np.array([0.0, 0.0, GRASP_OFFSET]))
    region = problem.target_error(pinch, target)  # what success reads
    outside = np.maximum(0, region[:, 0] - PREGRASP_RADIUS) + np.maximum(
        0, region[:, 1] - PREGRASP_HEIGHT
    )
    cost = (
        params.w_goal * (err[:, 0] + err[:, 1])
        + params.w_region * outside
        + params.w_disturbance * problem.displacement(final).sum(axis=1)
        + params.w_height * problem.height_change(final).sum(axis=1)
        + DROP_COST * problem.dropped(final)
        + params.w_effort * np.sum(points**2, axis=(1, 2))
    )
    cost[bad] = np.inf
    return cost, final, problem.successes(final, pinch) & ~bad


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
    # Noise per control point and actuator: `noise` of the half range for a point of
    # `point_duration`, less for longer points, so each point's perturbation of the
    # configuration is alike whatever its length.
    durations = steps * world.TIMESTEP
    scale = (
        params.noise
        * (problem.ctrl_hi - problem.ctrl_lo)[None, :]
        / 2
        * np.minimum(1.0, params.point_duration / durations)[:, None]
    )
    step_size = 1.0  # adapted: x grow after an improvement (at most 1), x shrink after none
    best = np.clip(np.asarray(init_points, float), problem.ctrl_lo, problem.ctrl_hi)
    cost, _, ok = rollout_costs(problem, best[None], steps, params, runner)
    best_cost = float(cost[0])
    history = [best_cost]
    stale, it = 0, 0
    success = bool(ok[0])
    while (
        not success
        and it < params.iterations
        and stale < params.patience
        and time.perf_counter() - t0 < params.time_limit
    ):
        it += 1
        candidates = best[None] + rng.normal(size=(params.samples, *best.shape)) * (
            step_size * scale
        )
        cost, _, ok = rollout_costs(problem, candidates, steps, params, runner)
        # A successful rollout ends the search (the cheapest of them); else the cheapest.
        k = int(np.argmin(np.where(ok, cost, np.inf))) if ok.any() else int(np.argmin(cost))
        if ok[k] or cost[k] < best_cost:
            best, best_cost = candidates[k], float(cost[k])
            stale = 0
            step_size = min(1.0, step_size * params.grow)
        else:
            stale += 1
            step_size = max(params.min_step, step_size * params.shrink)
        history.append(best_cost)
        success = bool(ok[k])
    return StoResult(best, history, success, it, time.perf_counter() - t0)


@dataclasses.dataclass(frozen=True)
class Replay:
    """A control sequence stepped once more, recording what the evaluation reports."""

    time: np.ndarray  # (samples,) simulated time [s]
    xpos: np.ndarray  # (samples, nbody, 3) body positions [m]
    xquat: np.ndarray  # (samples, nbody, 4) body orientations (w, x, y, z)
    final_qpos: np.ndarray  # (nq,)
    contact_steps: int  # steps with any arm-obstacle contact
    obstacles_touched: np.ndarray  # (obstacles,) bool: the arm touched it


def replay(problem: Problem, points: np.ndarray, steps: np.ndarray, every: int = 4) -> Replay:
    """Step `points` (held for `steps`) from the start state with `mj_step`, sampling body
    poses every `every` steps and counting the arm's contacts with obstacles."""
    m = problem.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, problem.state0, problem.spec)
    mujoco.mj_forward(m, d)
    ctrl = problem.controls(np.asarray(points)[None], np.asarray(steps))[0]
    touched = np.zeros(len(problem.obstacle_qadr), bool)
    contact_steps = 0
    times, xpos, xquat = [d.time], [d.xpos.copy()], [d.xquat.copy()]
    for k, u in enumerate(ctrl, start=1):
        d.ctrl[:] = u
        mujoco.mj_step(m, d)
        if d.ncon:
            g = d.contact.geom[: d.ncon]
            arm_obstacle = (
                problem.robot_geom[g[:, 0]] & (problem.obstacle_of_geom[g[:, 1]] >= 0)
            ) | (problem.robot_geom[g[:, 1]] & (problem.obstacle_of_geom[g[:, 0]] >= 0))
            if arm_obstacle.any():
                contact_steps += 1
                hit = problem.obstacle_of_geom[g[arm_obstacle]].max(axis=1)
                touched[hit] = True
        if k % every == 0 or k == len(ctrl):
            times.append(d.time)
            xpos.append(d.xpos.copy())
            xquat.append(d.xquat.copy())
    return Replay(
        np.array(times), np.array(xpos), np.array(xquat), d.qpos.copy(), contact_steps, touched
    )
