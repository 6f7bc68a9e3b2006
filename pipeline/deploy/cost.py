"""The optimiser's cost of a rollout, priced along the whole trajectory as the lineage does.

The same cost for every method. After the Leeds STO (`rpapallas/hitl_trajopt`,
StraightLineOptimizer, docs/robot.md): the lineage prices the state at the end of every
control (a few a second); here the trajectory is cut into ticks of `tick` seconds, each
tick a state priced with the worst value of its simulation steps, so nothing between two
states goes unpriced. Each tick pays for

- a contact force of the robot on an object at or above `force_limit`: `w_force` x F
  (the lineage: 50 x F above 60 N);
- the robot touching a fixed part, the table or the floor (a static collision: the lineage
  300-1000): `w_fixed`;
- each object off the table plane (the lineage's edge cost, 300): `w_edge`;

and the final state pays for

- the pinch site's distance d to the pre-grasp point (the target's axis at grasp height):
  `w_goal` per metre the target lies outside the pre-grasp region (the lineage: 2000 x d
  beyond its goal threshold), plus d;
- each obstacle within `outcome.NEAR_HAND` of the space between the fingers: `w_near`
  (the lineage: 500 per obstacle within 3 cm of the hand);
- each object hanging over the table's edge (strict success fails on it): `w_edge`;
- each toppled object, the target included: `w_topple`; and the obstacles' height change
  (`mpc_with_pf`'s object height cost), `w_height` per metre;
- control effort, `w_effort` x the sum of squared control points.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.deploy import world
from pipeline.deploy.outcome import FORCE_LIMIT, Outcome, contact_forces, fixed_contacts, off_table
from pipeline.deploy.problem import Problem
from pipeline.deploy.scenes import GRASP_HEIGHT, TARGET_HEIGHT

GRASP_OFFSET = GRASP_HEIGHT - TARGET_HEIGHT / 2  # m, the pre-grasp point above the target centre


@dataclasses.dataclass(frozen=True)
class Weights:
    """Cost weights (units in the module docstring)."""

    tick: float = 0.1  # s
    force_limit: float = FORCE_LIMIT  # N
    w_force: float = 50.0
    w_fixed: float = 300.0
    w_edge: float = 300.0
    w_goal: float = 2000.0
    w_near: float = 500.0
    w_topple: float = 300.0
    w_height: float = 50.0
    w_effort: float = 0.01


def _per_tick(values: np.ndarray, tick_steps: int) -> np.ndarray:
    """Max of (K, T, ...) values over each tick of `tick_steps` steps -> (K, ticks, ...)."""
    starts = np.arange(0, values.shape[1], tick_steps)
    return np.maximum.reduceat(values, starts, axis=1)


def along(problem: Problem, states: np.ndarray, sensors: np.ndarray, w: Weights) -> np.ndarray:
    """The per-tick part of the cost of K rollouts (K, T, nstate) with their sensor data
    (K, T, nsensordata) -> (K,)."""
    tick_steps = max(1, round(w.tick / world.TIMESTEP))
    force = _per_tick(contact_forces(problem, sensors), tick_steps)  # (K, ticks, n + 1)
    fixed = _per_tick(fixed_contacts(problem, sensors), tick_steps)
    off = _per_tick(off_table(problem, problem.object_positions(problem.qpos(states))), tick_steps)
    return (
        w.w_force * np.where(force >= w.force_limit, force, 0.0).sum(axis=(1, 2))
        + w.w_fixed * fixed.sum(axis=1)
        + w.w_edge * off.sum(axis=(1, 2))
    )


def final(problem: Problem, qpos: np.ndarray, result: Outcome, w: Weights) -> float:
    """The final-state part of the cost of one rollout: its final qpos (nq,) and Outcome."""
    target = problem.object_positions(qpos)[-1] + np.array([0.0, 0.0, GRASP_OFFSET])
    distance = float(np.linalg.norm(np.asarray(result.pinch) - target))
    outside = max(0.0, result.error_horizontal_m - world.PREGRASP_RADIUS) + max(
        0.0, result.error_vertical_m - world.PREGRASP_HEIGHT
    )
    z = problem.obstacle_qadr + 2
    height = float(np.abs(qpos[z] - problem.qpos0[z]).sum())
    return (
        w.w_goal * outside
        + distance
        + w.w_near * result.near_hand
        + w.w_edge * result.boundary
        + w.w_topple * (result.toppled + result.target_toppled)
        + w.w_height * height
    )


def effort(points: np.ndarray, w: Weights) -> np.ndarray:
    """(K,) effort of control sequences (K, points, 9)."""
    return w.w_effort * np.sum(points**2, axis=(1, 2))
