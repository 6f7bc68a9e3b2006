"""The robot evaluator can tell planners apart: its power checks on seeded scenes, success
detection on hand-set states, and a cost priced along the trajectory."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.deploy import cost, init, power, sto
from pipeline.deploy.outcome import FORCE_LIMIT, assess
from pipeline.deploy.scenes import make_scene
from pipeline.deploy.tasks import Shared, Task, run_task
from pipeline.params import DeployParams, OptimiserParams

SEED = DeployParams().seed  # the scenes the reports use


@pytest.fixture(scope="module")
def gen1():
    return [make_scene("generalisation_1", SEED, k) for k in range(20)]


def test_success_detection_on_hand_set_final_states():
    cases = {c["case"]: c for c in power.detection_cases()}
    for c in cases.values():
        assert c["success"] == c["success_expected"], c
        assert c["strict_success"] == c["strict_expected"], c
    assert cases["target in the open hand, all upright"]["strict_success"]
    # A toppled box lying between the fingers is found on its true pose.
    assert cases["a toppled obstacle between the fingers"]["intruders"] == 1
    assert cases["an obstacle toppled where it stood"]["intruders"] == 0
    assert cases["an obstacle over the table's edge"]["boundary"] == 1
    assert cases["an obstacle fallen off the table"]["dropped"] == 1
    assert cases["the target knocked over in the hand"]["target_toppled"]


def test_the_line_alone_rarely_reaches_strict_success(gen1):
    strict = []
    for scene in gen1:
        problem, _ = init.start_problem(scene)
        initial = init.straight_line(problem)
        strict.append(sto.execute(problem, initial.points, initial.steps).outcome.strict_success)
    assert np.mean(strict) <= power.FLOOR_MAX


def _check(scene, index: int, method: str, check: str) -> dict | None:
    """One power check's run, as the sweep runs it (no optimisation, no models)."""
    task = Task(scene.to_dict(), index, method, 0, (0,), "key", check)
    return run_task(task, Shared(OptimiserParams(), "corrected", None))["row"]


def test_immovable_obstacles_on_the_line_stop_it(gen1):
    rows = [_check(s, k, "line", "immovable_line") for k, s in enumerate(gen1[:10])]
    blocked = [r for r, s in zip(rows, gen1, strict=False) if power.on_line(s).any()]
    assert len(blocked) >= 5  # most scenes have something on the line
    assert not any(r["success"] for r in blocked)
    assert all(r["iterations"] == 0 and r["check"] == "immovable_line" for r in rows)


def test_a_free_corridor_succeeds_in_most_scenes_that_have_one(gen1):
    rows = [_check(s, k, "corridor", "free_corridor") for k, s in enumerate(gen1)]
    ran = [r for r in rows if r is not None]
    assert len(ran) == sum(s.corridor for s in gen1) >= 10  # none where there is no corridor
    assert np.mean([r["strict_success"] for r in ran]) > power.CORRIDOR_MIN


def test_the_cost_is_priced_along_the_trajectory():
    problem, _ = init.start_problem(make_scene("generalisation_1", SEED, 0))
    initial = init.straight_line(problem)
    ev = sto.Roller(problem, 1, cost.Weights())(initial.points[None], initial.steps)
    w = cost.Weights()
    base = cost.along(problem, ev.states, np.zeros_like(ev.sensors), w)[0]
    spike = np.zeros_like(ev.sensors)
    middle = spike.shape[1] // 2
    spike[0, middle, problem.force_adr[0]] = [w.force_limit + 10.0, 0.0, 0.0]  # one step
    priced = cost.along(problem, ev.states, spike, w)[0]
    assert priced - base == pytest.approx(w.w_force * (w.force_limit + 10.0))
    for adr in problem.fixed_adr:  # the table, then the floor
        fixed = np.zeros_like(ev.sensors)
        fixed[0, : round(0.25 / 0.005), adr] = 1  # 0.25 s on a fixed part: 3 ticks
        assert cost.along(problem, ev.states, fixed, w)[0] - base == pytest.approx(3 * w.w_fixed)


def test_an_object_over_the_edge_is_priced():
    problem, _ = init.start_problem(make_scene("generalisation_1", SEED, 0))
    q = problem.qpos0
    outcome = assess(problem, q)
    w = cost.Weights()
    over = dataclasses.replace(outcome, boundary=outcome.boundary + 1)
    assert cost.final(problem, q, over, w) - cost.final(problem, q, outcome, w) == w.w_edge


SMALL = OptimiserParams(samples=8, iterations=6, patience=15, budget_steps=40_000)


def test_sto_keeps_the_cheapest_sequence_and_judges_it():
    problem, _ = init.start_problem(make_scene("generalisation_1", SEED, 1))
    initial = init.straight_line(problem)
    result = sto.optimise(
        problem, initial.points, initial.steps, SMALL, np.random.default_rng(0), threads=2
    )
    history = np.array(result.history_cost)
    assert np.all(np.diff(history) <= 0) and np.isfinite(history).all()
    assert result.outcome.clean_success or history[-1] < history[0]
    assert result.stop in sto.STOPS and (result.stop == "clean") == result.outcome.clean_success
    assert result.history_flags[-1] == result.outcome.flags
    steps = np.diff(result.history_steps)
    per_rollout = int(initial.steps.sum()) + problem.settle_steps
    assert np.all(steps == SMALL.samples * per_rollout)  # every iteration's rollouts counted
    assert result.steps <= SMALL.budget_steps and result.iterations <= SMALL.iterations
    # The kept sequence's verdict is what a fresh rollout of it says (never a noisy sample's).
    replay = sto.execute(problem, result.points, initial.steps)
    assert replay.outcome == result.outcome
    # ... and the search does not depend on how its rollouts fall on threads (each starts
    # with no warm start of the solver).
    alone = sto.optimise(
        problem, initial.points, initial.steps, SMALL, np.random.default_rng(0), threads=1
    )
    assert alone.history_cost == result.history_cost and alone.outcome == result.outcome


def test_the_search_stops_by_its_rules():
    problem, _ = init.start_problem(power.detection_scene())
    clean = assess(problem, power.grasp_state(problem))
    assert clean.clean_success
    assert sto.stop_reason(SMALL, clean, 0, 0, 0) == "clean"
    dirty = dataclasses.replace(clean, fixed_contact=True)
    assert dirty.strict_success and not dirty.clean_success
    assert sto.stop_reason(SMALL, dirty, 6, 0, 0) == "iterations"
    assert sto.stop_reason(SMALL, dirty, 5, 40_001, 0) == "budget"
    assert sto.stop_reason(SMALL, dirty, 5, 40_000, 15) == "patience"
    assert sto.stop_reason(SMALL, dirty, 5, 40_000, 14) == ""
    pushed = dataclasses.replace(clean, max_force_n=FORCE_LIMIT)
    assert pushed.strict_success and not pushed.clean_success
    assert dataclasses.replace(clean, max_force_n=FORCE_LIMIT - 1).clean_success


def test_an_optimisation_on_one_thread_is_the_same_run_again():
    """The sweep's setting (deploy.threads 1): the same seed gives the same control sequence,
    whatever ran before it in the process (with 2 rollout threads the first run of a process
    differed from later ones in the 4th digit of a cost: docs/robot.md)."""
    problem, _ = init.start_problem(make_scene("generalisation_1", SEED, 1))
    initial = init.straight_line(problem)
    runs = [
        sto.optimise(problem, initial.points, initial.steps, SMALL, np.random.default_rng(0))
        for _ in range(2)
    ]
    assert runs[0].history_cost == runs[1].history_cost and runs[0].steps == runs[1].steps
    assert np.array_equal(runs[0].points, runs[1].points)
