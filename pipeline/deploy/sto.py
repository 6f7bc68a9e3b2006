"""Physics-based stochastic trajectory optimisation (STO) of the mobile Jaco's controls.

After Agboh and Dogar (WAFR 2018, Humanoids 2018) and the Leeds optimisers of that lineage
(docs/robot.md, "STO"). Each iteration samples K noisy control sequences around the kept
one and rolls them all out in MuJoCo (`mujoco.rollout`), prices each along its trajectory
(`cost`), and keeps the cheapest sequence seen so far (`mpc_with_pf`: the minimum over the
samples and the kept one):

- `greedy`: the cheapest of the samples and the kept sequence is kept;
- `softmax`: the samples are also averaged with weights exp(-h (c - c_min) / (c_max - c_min)),
  h = 10 (`hitl_trajopt`'s probabilistic update, over whole rollouts); the average is rolled
  out and takes part in the minimum.

The noise is Gaussian per control point and actuator, `noise` of the half range for a point
of `POINT_DURATION`, less for longer points, times a step size that shrinks after an
iteration without improvement and grows back after one with. Success is judged on the kept
sequence only, never on a noisy sample: the search stops as soon as the kept sequence is a
clean success (`outcome.Outcome.clean_success`), after `iterations` iterations, when the next
iteration would exceed `budget_steps` (simulation steps over all rollouts, the initial one
included: the same budget for every method, so a longer sequence gets fewer iterations), or
after `patience` iterations in which the kept cost fell by no more than `IMPROVEMENT` (the
lineage's local minimum). Every rule counts in simulation, so the outcome does not depend on
the machine; `wall_cap` [s] is only a far safety cap, and a run that reaches it says so.
"""

from __future__ import annotations

import dataclasses
import time

import mujoco
import numpy as np
from mujoco import rollout

from pipeline.deploy import cost, world
from pipeline.deploy.outcome import Outcome, assess, contact_forces, fixed_contacts
from pipeline.deploy.problem import Problem
from pipeline.params import OptimiserParams

SOFTMAX_H = 10.0
POINT_DURATION = 0.5  # s: a control point this long gets the full noise
GROW, SHRINK, MIN_STEP = 1.25, 0.7, 0.1  # the step size's factors and floor
IMPROVEMENT = 0.01  # a fall of the kept cost by no more than this is no improvement (lineage)
STOPS = ("clean", "iterations", "budget", "patience", "wall_cap")  # why a search ended


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """K rollouts of K control sequences."""

    cost: np.ndarray  # (K,)
    outcomes: list[Outcome]
    states: np.ndarray  # (K, T, nstate)
    sensors: np.ndarray  # (K, T, nsensordata)


@dataclasses.dataclass(frozen=True)
class StoResult:
    """What one optimisation returned, and its history: after the initial rollout (entry 0)
    and after every iteration, the steps simulated so far, the kept sequence's cost and its
    verdicts (`Outcome.flags`)."""

    points: np.ndarray  # (control_points, 9) the kept control sequence
    outcome: Outcome  # the kept sequence's
    history_steps: list[int]
    history_cost: list[float]
    history_flags: list[int]
    iterations: int
    rollouts: int
    stop: str  # one of STOPS
    seconds: float  # wall-clock
    cpu_seconds: float  # this process's CPU time (its rollout threads included)

    @property
    def steps(self) -> int:
        """Simulation steps over every rollout."""
        return self.history_steps[-1]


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
        # Every rollout starts from the same state with no warm start: without
        # `initial_warmstart` each one would inherit the solver's warm start from whichever
        # rollout its thread's MjData ran before, and a kept sequence replayed alone could
        # end otherwise (seen: 2 of 270 optimised runs' verdicts, errors of 1e-6 m).
        states, sensors = self.runner.rollout(
            p.model,
            self.datas,
            np.tile(p.state0, (len(points), 1)),
            ctrl,
            initial_warmstart=np.zeros((len(points), p.model.nv)),
        )
        bad = ~(np.isfinite(states).all(axis=(1, 2)) & np.isfinite(sensors).all(axis=(1, 2)))
        if bad.any():  # diverged physics: priced out, never kept
            states = np.where(bad[:, None, None], p.state0, states)
            sensors = np.where(bad[:, None, None], 0.0, sensors)
        finals = p.qpos(states[:, -1])
        fixed = fixed_contacts(p, sensors).any(axis=1)
        force = contact_forces(p, sensors).max(axis=(1, 2), initial=0.0)
        outcomes = [assess(p, q, c, f) for q, c, f in zip(finals, fixed, force, strict=True)]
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


def _softmax_mean(candidates: np.ndarray, costs: np.ndarray) -> np.ndarray | None:
    """The cost-weighted mean of the samples (`hitl_trajopt`'s weights over whole rollouts);
    None when every sample diverged."""
    finite = np.isfinite(costs)
    if not finite.any():
        return None
    c = np.where(finite, costs, costs[finite].max())
    weight = np.exp(-SOFTMAX_H * (c - c.min()) / max(c.max() - c.min(), 1e-8))
    return np.tensordot(weight / weight.sum(), candidates, axes=1)


def stop_reason(
    settings: OptimiserParams, kept: Outcome, iteration: int, next_steps: int, stale: int
) -> str:
    """Why the search ends before iteration `iteration` + 1 ('' while it goes on): the kept
    sequence is clean, the iteration cap is reached, the next iteration would take the run to
    `next_steps` simulation steps, past the budget, or `stale` iterations passed without an
    improvement."""
    if kept.clean_success:
        return "clean"
    if iteration >= settings.iterations:
        return "iterations"
    if next_steps > settings.budget_steps:
        return "budget"
    return "patience" if stale >= settings.patience else ""


def optimise(
    problem: Problem,
    init_points: np.ndarray,
    steps: np.ndarray,
    settings: OptimiserParams,
    rng: np.random.Generator,
    threads: int = 1,
    weights: cost.Weights | None = None,
) -> StoResult:
    """Optimise from `init_points` (points, 9), each held for `steps` simulation steps."""
    t0, c0 = time.perf_counter(), time.process_time()
    steps = np.asarray(steps, int)
    per_rollout = int(steps.sum()) + problem.settle_steps
    roll = Roller(problem, threads, weights or cost.Weights())
    durations = steps * world.TIMESTEP
    scale = (
        settings.noise
        * (problem.ctrl_hi - problem.ctrl_lo)[None, :]
        / 2
        * np.minimum(1.0, POINT_DURATION / durations)[:, None]
    )
    kept = np.clip(np.asarray(init_points, float), problem.ctrl_lo, problem.ctrl_hi)
    first = roll(kept[None], steps)
    kept_cost, kept_outcome = float(first.cost[0]), first.outcomes[0]
    rollouts, iteration, stale, step_size = 1, 0, 0, 1.0
    history = ([per_rollout], [kept_cost], [kept_outcome.flags])
    per_iteration = settings.samples + (settings.update == "softmax")  # + the averaged one

    while True:
        stop = stop_reason(
            settings, kept_outcome, iteration, (rollouts + per_iteration) * per_rollout, stale
        )
        stop = stop or ("wall_cap" if time.perf_counter() - t0 >= settings.wall_cap else "")
        if stop:
            break
        iteration += 1
        noise = rng.normal(size=(settings.samples, *kept.shape)) * (step_size * scale)
        candidates = np.clip(kept[None] + noise, problem.ctrl_lo, problem.ctrl_hi)
        ev = roll(candidates, steps)
        rollouts += settings.samples
        costs, outcomes = list(ev.cost), list(ev.outcomes)
        if settings.update == "softmax":
            mean = _softmax_mean(candidates, ev.cost)
            if mean is not None:
                averaged = roll(mean[None], steps)
                candidates = np.concatenate([candidates, mean[None]])
                costs.append(float(averaged.cost[0]))
                outcomes.append(averaged.outcomes[0])
            rollouts += 1
        k = int(np.argmin(costs))
        improved = costs[k] < kept_cost - IMPROVEMENT
        if costs[k] < kept_cost:
            kept, kept_cost, kept_outcome = candidates[k], float(costs[k]), outcomes[k]
        if improved:
            stale, step_size = 0, min(1.0, step_size * GROW)
        else:
            stale, step_size = stale + 1, max(MIN_STEP, step_size * SHRINK)
        for part, value in zip(
            history, (rollouts * per_rollout, kept_cost, kept_outcome.flags), strict=True
        ):
            part.append(value)
    return StoResult(
        points=kept,
        outcome=kept_outcome,
        history_steps=history[0],
        history_cost=history[1],
        history_flags=history[2],
        iterations=iteration,
        rollouts=rollouts,
        stop=stop,
        seconds=time.perf_counter() - t0,
        cpu_seconds=time.process_time() - c0,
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
    fixed_steps: int  # steps with the robot touching the table or the floor
    contacts: list[tuple[float, str, float]]  # (time [s], object, force [N]) at each onset


def execute(
    problem: Problem, points: np.ndarray, steps: np.ndarray, every: int = 4, threads: int = 1
) -> Execution:
    """Roll `points` (held for `steps`) out once more, as the optimiser did, and read what
    happened: the outcome, contacts and body poses every `every` steps."""
    roll = Roller(problem, threads, cost.Weights())
    ev = roll(np.asarray(points, float)[None], np.asarray(steps, int))
    states, sensors = ev.states[0], ev.sensors[0]
    force = contact_forces(problem, sensors)  # (T, n + 1)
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
        fixed_steps=int(fixed_contacts(problem, sensors).sum()),
        contacts=contacts,
    )
