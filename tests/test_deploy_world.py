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
    made = [scenes.make_scene("generalisation_1", 7, k) for k in range(40)]
    for s in made:
        assert len(s.obstacles) == 6 and s.target_x == 0.0 and s.start_x == 0.0
        assert all(0.5 <= o.mass <= 1.0 and o.friction == 0.3 for o in s.obstacles)
        _rows_ok(s)
        assert s.corridor == (s.corridor_width >= scenes.HAND_WIDTH + 2 * scenes.CORRIDOR_MARGIN)
    assert len({round(s.table_width, 6) for s in made}) == 40  # sizes vary
    assert scenes.make_scene("generalisation_1", 7, 3) == made[3]  # seeded, a prefix
    # Most scenes have a corridor for the robot's hand; some need an obstacle moved.
    share = np.mean([s.corridor for s in made])
    assert 0.6 <= share < 0.95, share


@pytest.mark.parametrize("n", [5, 7, 9])
def test_generalisation_two_scenes(n):
    rng = np.random.default_rng(n)
    for k in range(10):
        s = scenes.generalisation_two(rng, k, n)
        assert len(s.obstacles) == n and np.isfinite(s.corridor_width)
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
        q[:2] = rng.uniform(-0.1, 0.1, 2)  # the base well inside its travel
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


def test_hand_width_matches_the_meshes():
    """HAND_WIDTH (the corridor's and the gap closing's hand) is the closed Jaco hand's
    width across its fingers, measured from its collision meshes."""
    from pipeline.deploy import init

    problem, _ = init.start_problem(scenes.make_scene("generalisation_1", 7, 0))
    m, d = problem.model, problem.data
    site, rot = d.site_xpos[problem.site], d.site_xmat[problem.site].reshape(3, 3)
    across = []
    for g in range(m.ngeom):
        name = m.body(m.geom_bodyid[g]).name
        if "jaco_hand" not in name or m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        mesh = m.geom_dataid[g]
        a, n = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
        world_v = d.geom_xpos[g] + m.mesh_vert[a : a + n] @ d.geom_xmat[g].reshape(3, 3).T
        across.append(((world_v - site) @ rot)[:, 0])  # the site's x: across the fingers
    across = np.concatenate(across)
    assert across.max() - across.min() == pytest.approx(scenes.HAND_WIDTH, abs=0.005)


def _push_box(mass: float) -> float:
    """How far [m] the robot's hand moves a box of `mass` kg in its way when the base drives
    at full speed for 2 s."""
    import dataclasses

    from pipeline.deploy import init
    from pipeline.deploy import problem as problem_module

    scene = scenes.make_scene("generalisation_1", 7, 0)
    pinch = init.start_position(scene)
    box = scenes.Obstacle("box", "box", 0.0, pinch[1] + 0.08, 0.12, 0.06, mass=mass)
    scene = dataclasses.replace(scene, obstacles=(box,))
    problem, _ = init.start_problem(scene)
    points = np.zeros((1, 9))
    points[0, 1] = world.BASE_SPEED  # base forward
    ctrl = problem.controls(points[None], np.array([round(2.0 / world.TIMESTEP)]))[0]
    m, d = problem.model, mujoco.MjData(problem.model)
    mujoco.mj_setState(m, d, problem.state0, problem.spec)
    for u in ctrl:
        d.ctrl[:] = u
        mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)
    start = problem_module.Problem.object_positions(problem, problem.qpos0)[0]
    return float(np.linalg.norm(problem.object_positions(d.qpos)[0, :2] - start[:2]))


def test_the_robot_pushes_a_light_box_but_not_an_immovable_one():
    assert _push_box(1.0) > 0.1  # 1 kg at mu 0.3: 3 N
    assert _push_box(1000.0) < 0.005  # 2,900 N, beyond the base's force limit


def test_grasp_zone_lies_between_the_open_fingers():
    from pipeline.deploy import init, power

    problem, _ = init.start_problem(power.detection_scene())
    d = problem.scratch
    d.qpos[:] = power.grasp_state(problem)
    mujoco.mj_kinematics(problem.model, d)
    site, rot = d.site_xpos[problem.site], d.site_xmat[problem.site].reshape(3, 3)

    def across(body: str) -> float:  # along the site's x: across the fingers
        b = mujoco.mj_name2id(problem.model, mujoco.mjtObj.mjOBJ_BODY, body)
        return float(((d.xpos[b] - site) @ rot)[0])

    tips = [across(f"jaco_arm/jaco_hand/b_finger_tip_{k}") for k in (1, 2)]
    zone = float(((d.geom_xpos[problem.grasp_zone] - site) @ rot)[0])
    assert min(tips) < zone < max(tips)
    assert max(tips) - min(tips) > 2 * world.GRASP_ZONE_HALF[0]  # the fingers are open


def test_initial_sequences_reach_their_waypoints(sample_models):
    from pipeline.core.modes import quirks
    from pipeline.deploy import ik, init
    from pipeline.models import TrainedModels

    scene = scenes.generalisation_two(np.random.default_rng(0), 0, 7)
    problem, start = init.start_problem(scene)
    assert start.converged  # the robot starts at the start pose, heading start_yaw
    pinch, rotation = ik.site_pose(problem.model, problem.data)
    np.testing.assert_allclose(pinch, init.start_position(scene), atol=1e-3)
    np.testing.assert_allclose(
        rotation, ik.grasp_rotation(scene.start_yaw, init.REACH_PITCH), atol=1e-2
    )
    models = TrainedModels(sample_models / "reference" / "fold_0")
    for initial in (init.straight_line(problem), init.hlp(problem, models, quirks("reference"))):
        assert initial.ik_converged
        np.testing.assert_allclose(initial.waypoints[-1, :2], (scene.target_x, scene.target_y))
        assert initial.labels[-2:] == ["approach", "target"]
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
        travel = np.linalg.norm(
            np.diff(np.vstack([init.start_position(scene), initial.waypoints]), axis=0), axis=1
        )
        speed = travel / (initial.steps * world.TIMESTEP)
        assert speed.max() <= init.HAND_SPEED + 1e-6  # a person's hand speed, not a robot's


def test_the_hand_is_closed_travelling_and_opens_for_the_last_segment():
    from pipeline.deploy import init

    problem, _ = init.start_problem(scenes.make_scene("generalisation_1", 7, 0))
    initial = init.straight_line(problem)
    ctrl = problem.controls(initial.points[None], initial.steps)[0]
    fingers = ctrl[:, problem.finger_act]
    opening = int(initial.steps[:-1].sum())
    assert np.all(fingers[:opening] == world.FINGER_CLOSE)
    assert np.all(fingers[opening:] == -world.FINGER_CLOSE)


def test_pushes_are_sideways_stop_short_of_the_neighbours_and_stay_on_the_table():
    import dataclasses

    from pipeline.deploy import init

    for k in range(10):
        scene = scenes.make_scene("generalisation_1", 7, k)
        for i, o in enumerate(scene.obstacles):
            for block in ("LL", "FR", "BB", "FF"):
                side, distance = init.push(scene, i, block)
                assert side in (-1, 1)
                need = o.width / 2 + scenes.HAND_WIDTH / 2 + scenes.CORRIDOR_MARGIN
                assert 0 <= distance <= need + 1e-12
                # Never into the neighbour or past the table's edge (with a margin).
                assert distance <= init._room(scene, i, side) - scenes.CORRIDOR_MARGIN + 1e-9
                end = o.x + side * distance
                assert abs(end) + o.width / 2 <= scene.table_width / 2 - init.PUSH_EDGE + 1e-9
    # One box right of the start-target line with room on both sides: Cd's side is kept;
    # FF and BB (no side) push away from the line, and far enough to clear the passage.
    box = scenes.Obstacle("box", "box", 0.05, 0.25, 0.1, 0.06)
    scene = dataclasses.replace(scenes.make_scene("generalisation_1", 7, 0), obstacles=(box,))
    need = box.width / 2 + scenes.HAND_WIDTH / 2 + scenes.CORRIDOR_MARGIN
    assert init.push(scene, 0, "LL") == (-1, pytest.approx(need))
    assert init.push(scene, 0, "FR") == (1, pytest.approx(need))
    assert init.push(scene, 0, "FF")[0] == 1 and init.push(scene, 0, "BB")[0] == 1


def test_deploy_params_are_checked(tmp_path):
    from pipeline.cli import main

    for bad in (
        "conditions: [generalisation_3]",
        "methods: [hlp, magic]",
        "optimiser: {update: newton}",
        "workers: -1",
        "optimiser: {noise: high}",
        "ray_address: 3",
    ):
        (tmp_path / "params.yaml").write_text(f"deploy:\n  {bad}\n")
        assert main(["deploy", "--params", str(tmp_path / "params.yaml")]) == 2, bad


def test_the_initial_sequences_speed_is_one_setting():
    from pipeline.deploy import init
    from pipeline.params import DeployParams

    assert DeployParams().speed_fraction == init.SPEED_FRACTION  # params.py's default is init's
