"""The robot evaluator can tell planners apart: its power checks on seeded scenes, success
detection on hand-set states, and a cost priced along the trajectory."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.deploy import cost, init, power, sto
from pipeline.deploy.outcome import assess
from pipeline.deploy.scenes import make_scene
from pipeline.params import DeployParams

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


def test_immovable_obstacles_on_the_line_stop_it(gen1):
    result = power.immovable_line(gen1[:10])
    assert result["scenes"] >= 5  # most scenes have something on the line
    assert result["successes"] == 0


def test_a_free_corridor_succeeds_in_most_scenes_that_have_one(gen1):
    result = power.corridor_runs(gen1)
    assert result["scenes"] >= 10
    assert result["strict_rate"] > power.CORRIDOR_MIN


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
    table = np.zeros_like(ev.sensors)
    table[0, : round(0.25 / 0.005), problem.table_adr] = 1  # 0.25 s on the table: 3 ticks
    assert cost.along(problem, ev.states, table, w)[0] - base == pytest.approx(3 * w.w_table)


def test_an_object_over_the_edge_is_priced():
    problem, _ = init.start_problem(make_scene("generalisation_1", SEED, 0))
    q = problem.qpos0
    outcome = assess(problem, q)
    w = cost.Weights()
    over = dataclasses.replace(outcome, boundary=outcome.boundary + 1)
    assert cost.final(problem, q, over, w) - cost.final(problem, q, outcome, w) == w.w_edge


def test_sto_never_worsens_and_improves_on_a_scene():
    problem, _ = init.start_problem(make_scene("generalisation_1", SEED, 1))
    initial = init.straight_line(problem)
    params = sto.StoParams(budget_steps=40_000, samples=8, threads=2)
    result = sto.optimise(problem, initial.points, initial.steps, params, np.random.default_rng(0))
    history = np.array(result.cost_history)
    assert np.all(np.diff(history) <= 0) and np.isfinite(history).all()
    assert result.strict_success or history[-1] < history[0]
    # The returned sequence's verdict is what a fresh rollout of it says.
    replay = sto.execute(problem, result.points, initial.steps)
    assert replay.outcome.strict_success == result.strict_success
    assert result.steps <= params.budget_steps and not result.capped  # counted in simulation


def test_an_optimisation_on_one_thread_is_the_same_run_again():
    """The sweep's setting (deploy.threads 1): the same seed gives the same control sequence,
    whatever ran before it in the process (with 2 rollout threads the first run of a process
    differed from later ones in the 4th digit of a cost: docs/decisions.md)."""
    problem, _ = init.start_problem(make_scene("generalisation_1", SEED, 1))
    initial = init.straight_line(problem)
    params = sto.StoParams(budget_steps=40_000, samples=8, threads=1)
    runs = [
        sto.optimise(problem, initial.points, initial.steps, params, np.random.default_rng(0))
        for _ in range(2)
    ]
    assert runs[0].cost_history == runs[1].cost_history and runs[0].steps == runs[1].steps
    assert np.array_equal(runs[0].points, runs[1].points)
