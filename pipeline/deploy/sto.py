"""Physics-based stochastic trajectory optimisation (STO) of the mobile Jaco's controls.

After Agboh and Dogar (WAFR 2018, Humanoids 2018) and the Leeds optimisers summarised in
sto-notes.md. Each iteration samples K noisy control sequences around the current one and
rolls them all out in MuJoCo (`mujoco.rollout`, one thread per core it is given), prices
each along its trajectory (`cost`), and updates the sequence:

- `greedy`: the cheapest sample replaces the current sequence if it is cheaper;
- `softmax`: the samples are averaged with weights exp(-h (c - c_min) / (c_max - c_min)),
  h = 10 (`hitl_trajopt`'s probabilistic update, over whole rollouts), and the average or
  the cheapest sample, whichever costs less, replaces the current one if it is cheaper.

The noise is Gaussian per control point and actuator, `noise` of the half range for a point
of `point_duration`, less for longer points, times a step size that shrinks after an
iteration without improvement and grows back after one with. The search stops as soon as a
rollout reaches `strict_success` (the cheapest such rollout is returned), when the next
iteration would exceed `budget_steps` (simulation steps over all rollouts, the initial one
included: the same budget for every method, so a longer sequence gets fewer iterations),
or after `patience` iterations without improvement. Both rules count in simulation, so the
outcome does not depend on the machine; `wall_cap` [s] is only a far safety cap, and a run
that reaches it says so (`capped`).
"""

from __future__ import annotations

import dataclasses
import time

import mujoco
import numpy as np
from mujoco import rollout

from pipeline.deploy import cost, world
from pipeline.deploy.outcome import Outcome, assess
from pipeline.deploy.problem import Problem

SOFTMAX_H = 10.0


@dataclasses.dataclass(frozen=True)
class StoParams:
    """Attributes: samples per iteration, the budget in simulation steps, noise (fraction
    of each actuator's half range for a point of `point_duration` [s]), the step size's grow
    and shrink factors and floor, stop rules (patience in iterations; wall_cap [s], a safety
    cap only), the update rule, the cost weights and the rollout threads."""

    samples: int = 16
    budget_steps: int = 240_000
    noise: float = 0.3
    point_duration: float = 0.5
    grow: float = 1.25
    shrink: float = 0.7
    min_step: float = 0.1
    patience: int = 8
    wall_cap: float = 1800.0
    update: str = "greedy"
    weights: cost.Weights = dataclasses.field(default_factory=cost.Weights)
    threads: int = 2


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """K rollouts of K control sequences."""

    cost: np.ndarray  # (K,)
    outcomes: list[Outcome]
    states: np.ndarray  # (K, T, nstate)
    sensors: np.ndarray  # (K, T, nsensordata)

    @property
    def strict(self) -> np.ndarray:
        return np.array([o.strict_success for o in self.outcomes], bool)


@dataclasses.dataclass(frozen=True)
class StoResult:
    points: np.ndarray  # (control_points, 9) the returned control sequence
    cost_history: list[float]  # best cost after each iteration (index 0: the initial one)
    strict_success: bool  # the returned sequence's
    iterations: int
    rollouts: int
    seconds: float  # wall-clock
    cpu_seconds: float  # this process's CPU time (its rollout threads included)
    steps: int  # simulation steps over every rollout
    steps_to_success: int | None  # steps simulated up to the first strict success
    capped: bool  # stopped by the wall-clock cap (then machine-dependent)


class Roller:
    """Rolls control sequences of one problem out with `mujoco.rollout` and prices them."""

    def __init__(self, problem: Problem, threads: int, weights: cost.Weights):
        self.problem = problem
        self.weights = weights
        self.runner = rollout.Rollout(nthread=threads)
        self.datas = [mujoco.MjData(problem.model) for _ in range(threads)]

    def __call__(self, points: np.ndarray, steps: np.ndarray) -> Evaluation:
        """Roll out and price K sequences (K, points, 9), each point held `steps` steps."""
        p = self.problem
        ctrl = p.controls(points, steps)
        states, sensors = self.runner.rollout(
            p.model, self.datas, np.tile(p.state0, (len(points), 1)), ctrl
        )
        bad = ~(np.isfinite(states).all(axis=(1, 2)) & np.isfinite(sensors).all(axis=(1, 2)))
        if bad.any():  # diverged physics: priced out, never chosen
            states = np.where(bad[:, None, None], p.state0, states)
            sensors = np.where(bad[:, None, None], 0.0, sensors)
        finals = p.qpos(states[:, -1])
        outcomes = [assess(p, q) for q in finals]
        total = (
            cost.along(p, states, sensors, self.weights)
            + np.array(
                [cost.final(p, q, o, self.weights) for q, o in zip(finals, outcomes, strict=True)]
            )
            + cost.effort(points, self.weights)
        )
        total[bad] = np.inf
        if bad.any():
            outcomes = [
                dataclasses.replace(o, in_region=False) if b else o
                for o, b in zip(outcomes, bad, strict=True)
            ]
        return Evaluation(total, outcomes, states, sensors)


def optimise(
    problem: Problem,
    init_points: np.ndarray,
    steps: np.ndarray,
    params: StoParams,
    rng: np.random.Generator,
) -> StoResult:
    """Optimise from `init_points` (points, 9), each held for `steps` simulation steps."""
    t0, c0 = time.perf_counter(), time.process_time()
    steps = np.asarray(steps, int)
    per_rollout = int(steps.sum()) + problem.settle_steps
    roll = Roller(problem, params.threads, params.weights)
    durations = steps * world.TIMESTEP
    scale = (
        params.noise
        * (problem.ctrl_hi - problem.ctrl_lo)[None, :]
        / 2
        * np.minimum(1.0, params.point_duration / durations)[:, None]
    )
    step_size = 1.0
    best = np.clip(np.asarray(init_points, float), problem.ctrl_lo, problem.ctrl_hi)
    first = roll(best[None], steps)
    best_cost, success = float(first.cost[0]), bool(first.strict[0])
    history, stale, it, rollouts = [best_cost], 0, 0, 1
    per_iteration = params.samples + (params.update == "softmax")  # + the averaged one
    capped = False
    while (
        not success
        and (rollouts + per_iteration) * per_rollout <= params.budget_steps
        and stale < params.patience
    ):
        if time.perf_counter() - t0 >= params.wall_cap:
            capped = True
            break
        it += 1
        noise = rng.normal(size=(params.samples, *best.shape)) * (step_size * scale)
        candidates = np.clip(best[None] + noise, problem.ctrl_lo, problem.ctrl_hi)
        ev = roll(candidates, steps)
        rollouts += params.samples
        if ev.strict.any():
            k = int(np.argmin(np.where(ev.strict, ev.cost, np.inf)))
            best, best_cost, success = candidates[k], float(ev.cost[k]), True
            history.append(best_cost)
            break
        k = int(np.argmin(ev.cost))
        proposal, proposal_cost = candidates[k], float(ev.cost[k])
        if params.update == "softmax" and np.isfinite(ev.cost).any():
            c = np.where(np.isfinite(ev.cost), ev.cost, np.nanmax(ev.cost[np.isfinite(ev.cost)]))
            weight = np.exp(-SOFTMAX_H * (c - c.min()) / max(c.max() - c.min(), 1e-8))
            mean = np.tensordot(weight / weight.sum(), candidates, axes=1)
            averaged = roll(mean[None], steps)
            rollouts += 1
            if averaged.strict[0] or averaged.cost[0] < proposal_cost:
                proposal, proposal_cost = mean, float(averaged.cost[0])
                success = bool(averaged.strict[0])
        if success or proposal_cost < best_cost:
            best, best_cost = proposal, proposal_cost
            stale, step_size = 0, min(1.0, step_size * params.grow)
        else:
            stale, step_size = stale + 1, max(params.min_step, step_size * params.shrink)
        history.append(best_cost)
    return StoResult(
        best,
        history,
        success,
        it,
        rollouts,
        time.perf_counter() - t0,
        time.process_time() - c0,
        rollouts * per_rollout,
        rollouts * per_rollout if success else None,
        capped,
    )


@dataclasses.dataclass(frozen=True)
class Execution:
    """One control sequence executed: what the evaluation reports and the viewer draws."""

    outcome: Outcome
    cost: float
    time: np.ndarray  # (samples,) simulated time [s]
    xpos: np.ndarray  # (samples, nbody, 3) body positions [m]
    xquat: np.ndarray  # (samples, nbody, 4) body orientations (w, x, y, z)
    final_qpos: np.ndarray  # (nq,)
    contact_steps: int  # steps with a robot-obstacle contact
    touched: np.ndarray  # (obstacles,) bool: the robot touched it
    max_force: float  # N, the largest contact force of the robot on an object
    table_steps: int  # steps with the robot touching the table
    contacts: list[tuple[float, str, float]]  # (time [s], object, force [N]) at each onset


def execute(
    problem: Problem, points: np.ndarray, steps: np.ndarray, every: int = 4, threads: int = 1
) -> Execution:
    """Roll `points` (held for `steps`) out once more, as the optimiser did, and read what
    happened: the outcome, contacts and body poses every `every` steps."""
    roll = Roller(problem, threads, cost.Weights())
    ev = roll(np.asarray(points, float)[None], np.asarray(steps, int))
    states, sensors = ev.states[0], ev.sensors[0]
    force = np.linalg.norm(sensors[:, problem.force_adr], axis=-1)  # (T, n + 1)
    touching = force > 1e-6
    names = [o.name for o in problem.scene.obstacles] + ["target"]
    onsets = np.argwhere(touching & ~np.vstack([np.zeros((1, len(names)), bool), touching[:-1]]))
    times = states[:, 0]
    contacts = [(float(times[t]), names[k], float(force[t, k])) for t, k in onsets]
    m, d = problem.model, problem.scratch
    keep = np.unique(np.append(np.arange(0, len(states), every), len(states) - 1))
    xpos, xquat = [], []
    for q in problem.qpos(states[keep]):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        xpos.append(d.xpos.copy())
        xquat.append(d.xquat.copy())
    return Execution(
        outcome=ev.outcomes[0],
        cost=float(ev.cost[0]),
        time=times[keep] - times[0],
        xpos=np.array(xpos),
        xquat=np.array(xquat),
        final_qpos=problem.qpos(states[-1]).copy(),
        contact_steps=int(touching[:, :-1].any(axis=1).sum()),
        touched=touching[:, :-1].any(axis=0),
        max_force=float(force.max()) if force.size else 0.0,
        table_steps=int((sensors[:, problem.table_adr] > 0).sum()),
        contacts=contacts,
    )
