"""Robot scenes (seeded generators, JSON round trip) and their MuJoCo world."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from pipeline.core import taskspace as ts
from pipeline.deploy import scenes, world


def _rows_ok(scene: scenes.RobotScene) -> None:
    rects = scene.obstacle_rects()
    for y in scene.rows:
        row = rects[np.abs(rects[:, 1] - y) < 0.03]
        order = np.argsort(row[:, 0])
        left = row[order, 0] - row[order, 2] / 2
        right = row[order, 0] + row[order, 2] / 2
        assert (right[:-1] + scenes.CLEARANCE <= left[1:] + 1e-9).all()  # no overlap
        assert left.min() >= -scene.table_width / 2 and right.max() <= scene.table_width / 2


def test_generalisation_one_scenes():
    rng = np.random.default_rng(0)
    made = [scenes.generalisation_one(rng, k) for k in range(20)]
    for s in made:
        assert len(s.obstacles) == 6 and s.target_x == 0.0 and s.start_x == 0.0
        _rows_ok(s)
    assert len({round(s.table_width, 4) for s in made}) == 20  # sizes vary
    again = [scenes.generalisation_one(np.random.default_rng(0), 0)]
    assert again[0] == made[0]  # seeded


@pytest.mark.parametrize("n", [5, 7, 9])
def test_generalisation_two_scenes(n):
    rng = np.random.default_rng(n)
    for k in range(10):
        s = scenes.generalisation_two(rng, k, n)
        assert len(s.obstacles) == n
        assert {o.shape for o in s.obstacles} <= {"box", "cylinder"}
        assert s.start_y == 0.0 and abs(s.start_x) <= s.table_width / 2
        _rows_ok(s)
        # The planner reads these scenes: two rows, any number of obstacles a row.
        plan_scene = ts.planning_scene(
            s.obstacle_rects(),
            [o.name for o in s.obstacles],
            (s.target_x, s.target_y),
            (s.start_x, s.start_y),
            row_y=s.rows,
        )
        assert sorted(np.bincount(plan_scene.obstacle_row).tolist()) == sorted([n // 2, n - n // 2])


def test_scene_json_round_trip():
    s = scenes.generalisation_two(np.random.default_rng(1), 3, 7)
    assert scenes.RobotScene.from_dict(json.loads(json.dumps(s.to_dict()))) == s


@pytest.mark.parametrize(
    "make",
    [lambda r: scenes.generalisation_one(r, 0), lambda r: scenes.generalisation_two(r, 0, 9)],
)
def test_world_loads_and_steps_without_warnings(make):
    scene = make(np.random.default_rng(4))
    phys = world.physics(scene)
    m, d = phys.model.ptr, phys.data.ptr
    assert m.nu == 12  # base x, y, yaw + 6 arm joints + 3 fingers
    before = world.object_positions(phys, scene)
    for _ in range(400):  # 2 s
        mujoco.mj_step(m, d)
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
    assert all(w.number == 0 for w in d.warning)
    after = world.object_positions(phys, scene)
    for name, p in before.items():  # everything rests on the table
        assert np.linalg.norm(after[name] - p) < 0.005, name
        assert after[name][2] > scene.table_height


def test_ik_reaches_reachable_poses():
    from pipeline.deploy import ik

    scene = scenes.generalisation_one(np.random.default_rng(0), 0)
    phys = world.physics(scene)
    m, d = phys.model.ptr, phys.data.ptr
    qadr, _ = ik.robot_qpos_indices(m)
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in world.ROBOT_JOINTS]
    lo, hi = m.jnt_range[ids, 0], m.jnt_range[ids, 1]
    limited = m.jnt_limited[ids].astype(bool)
    rng = np.random.default_rng(1)
    for _ in range(10):
        q = world.HOME + rng.uniform(-0.5, 0.5, 9)
        q[limited] = np.clip(q[limited], lo[limited], hi[limited])
        probe = mujoco.MjData(m)
        probe.qpos[:] = d.qpos
        probe.qpos[qadr] = q
        mujoco.mj_kinematics(m, probe)
        position, rotation = ik.site_pose(m, probe)
        result = ik.solve(m, d, position, rotation, q0=world.HOME)
        assert result.converged
        assert result.position_error < 1e-3 and result.orientation_error < 1e-2
        assert np.all(result.qpos[limited] >= lo[limited] - 1e-9)
    # The simulation state is untouched.
    np.testing.assert_array_equal(d.qpos[qadr], world.HOME)


def test_sto_reduces_its_cost_on_a_small_scene():
    from pipeline.deploy import sto

    scene = scenes.generalisation_one(np.random.default_rng(0), 0)
    problem = sto.Problem(scene)
    params = sto.StoParams(iterations=6, samples=12)
    result = sto.optimise(
        problem, np.zeros((params.control_points, 9)), params, np.random.default_rng(0)
    )
    history = np.array(result.cost_history)
    assert np.all(np.diff(history) <= 0)  # greedy: never worse
    assert history[-1] < history[0] - 0.1  # and it does improve
    assert np.isfinite(history).all()


def test_success_detection_on_hand_set_final_states():
    from pipeline.deploy import ik, sto

    scene = scenes.generalisation_two(np.random.default_rng(2), 0, 5)
    problem = sto.Problem(scene)
    q = problem.qpos(problem.state0[None, :])[0].copy()
    target = q[problem.target_qadr : problem.target_qadr + 3]
    reach = ik.solve(problem.model, problem.data, target, q0=world.HOME)
    assert reach.converged
    qadr, _ = ik.robot_qpos_indices(problem.model)
    at_target = q.copy()
    at_target[qadr] = reach.qpos  # the gripper's pinch point on the target
    assert problem.success(at_target)
    assert not problem.success(q)  # the robot still at home, far from the target
    dropped = at_target.copy()
    a = problem.obstacle_qadr[0]
    dropped[a : a + 3] = [0.0, 0.3, scene.table_height - 0.2]  # fallen below the top
    assert not problem.success(dropped)
    assert problem.dropped(dropped[None])[0] == 1


def test_initial_sequences_reach_their_waypoints(sample_models):
    from pipeline.core.modes import quirks
    from pipeline.deploy import ik, init
    from pipeline.train.adapter import TrainedModels

    scene = scenes.generalisation_two(np.random.default_rng(0), 0, 7)
    problem, start = init.start_problem(scene)
    assert start.converged  # the robot starts at the start pose, heading start_yaw
    pinch, rotation = ik.site_pose(problem.model, problem.data)
    np.testing.assert_allclose(pinch, init.start_position(scene), atol=1e-3)
    np.testing.assert_allclose(rotation, ik.grasp_rotation(scene.start_yaw), atol=1e-2)
    models = TrainedModels(sample_models / "reference" / "fold_0")
    for initial in (init.straight_line(problem), init.hlp(problem, models, quirks("reference"))):
        assert initial.ik_converged
        np.testing.assert_allclose(initial.waypoints[-1, :2], (scene.target_x, scene.target_y))
        # Constant velocities held for whole steps integrate to each waypoint's IK solution.
        q = problem.robot_q0 + np.cumsum(
            initial.points * (initial.steps * world.TIMESTEP)[:, None], axis=0
        )
        probe = mujoco.MjData(problem.model)
        probe.qpos[:] = problem.data.qpos
        qadr, _ = ik.robot_qpos_indices(problem.model)
        for config, waypoint in zip(q, initial.waypoints, strict=True):
            probe.qpos[qadr] = config
            mujoco.mj_kinematics(problem.model, probe)
            assert np.linalg.norm(ik.site_pose(problem.model, probe)[0] - waypoint) < 2e-3
        limit = np.minimum(np.abs(problem.ctrl_lo), np.abs(problem.ctrl_hi))
        assert np.all(np.abs(initial.points) <= limit + 1e-9)  # within the velocity limits
    assert initial.labels[-1] == "Target"  # the HLP plan ends at the target


def test_push_directions():
    from pipeline.deploy import init

    np.testing.assert_allclose(init.push_direction("LL"), [-1, 0])
    np.testing.assert_allclose(init.push_direction("FR"), np.array([1, 1]) / np.sqrt(2))
    np.testing.assert_allclose(init.push_direction("BR"), [1, 0])  # no pulling: sideways
    np.testing.assert_allclose(init.push_direction("BB"), [0, 1])  # nothing sideways: forward


def test_deploy_smoke_one_scene(sample_models, tmp_path):
    """`hlp deploy` on one scene of two conditions: results, reports and recording."""
    import json

    import pyarrow.parquet as pq

    from pipeline import rerun_io, schemas
    from pipeline.cli import main

    (tmp_path / "params.yaml").write_text(
        "deploy:\n  scenes: 1\n  iterations: 3\n  mode: reference\n  rerun_scenes: 1\n"
    )
    code = main(
        [
            "deploy",
            "--models",
            str(sample_models),
            "--out",
            str(tmp_path / "deployed"),
            "--reports",
            str(tmp_path / "reports"),
            "--rrd",
            str(tmp_path / "deploy.rrd"),
            "--params",
            str(tmp_path / "params.yaml"),
            "--conditions",
            "generalisation_1",
            "generalisation_2_9",
            "--quiet",
        ]
    )
    assert code == 0
    table = pq.read_table(tmp_path / "deployed" / "results.parquet")
    schemas.validate(table, schemas.DEPLOY_RESULTS, "results")
    df = table.to_pandas()
    assert len(df) == 4 and set(df["method"]) == {"hlp", "sto"}
    assert (df["success"] == df["optimiser_success"]).all()  # the replay agrees with rollouts
    assert np.allclose(df["total_s"], df["init_s"] + df["opt_s"])
    report = json.loads((tmp_path / "reports" / "robot.json").read_text())
    for condition in ("generalisation_1", "generalisation_2_9"):
        for method in ("hlp", "sto"):
            r = report["table"][condition][method]
            assert r["scenes"] == 1 and r["successes"] == int(
                df[(df.condition == condition) & (df.method == method)]["success"].sum()
            )
    md = (tmp_path / "reports" / "robot.md").read_text()
    assert "Table II" in md and "Table III" in md and "(94%)" in md
    entities = rerun_io.summarize(tmp_path / "deploy.rrd")
    assert any(e.endswith("gen1_000_hlp/robot/arm") for e in entities)
    assert any(e.endswith("gen2_9_000_sto/objects/target") for e in entities)
    assert len(json.loads((tmp_path / "deployed" / "scenes.json").read_text())) == 2


def test_deploy_params_are_checked(tmp_path):
    from pipeline.cli import main

    (tmp_path / "params.yaml").write_text("deploy:\n  conditions: [generalisation_3]\n")
    assert main(["deploy", "--params", str(tmp_path / "params.yaml")]) == 2
