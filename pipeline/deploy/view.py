"""logs/deploy.rrd: robot runs drawn over simulated time (timeline `sim_time`).

MuJoCo's world frame is right-handed and z-up, as rerun's default: drawn as is. Per run:
the table, the robot (base, arm chain, fingers), the obstacles and the target at their
poses, the initial sequence's waypoints, the robot's contacts with objects as events (a
marker and a log line at each onset), and the verdict (success, strict success and why).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pipeline import rerun_io
from pipeline.deploy import world
from pipeline.deploy.scenes import TARGET_HEIGHT, TARGET_RADIUS, RobotScene
from pipeline.deploy.sto import Execution

CHAIN = ("base", *(f"jaco_arm/b_{k}" for k in range(1, 7)), "jaco_arm/jaco_hand/hand")
FINGERS = tuple(f"jaco_arm/jaco_hand/b_finger_tip_{k}" for k in range(1, 4))


@dataclasses.dataclass(frozen=True)
class DeployView:
    """One robot run.

    Attributes:
        time: simulated time [s], (n,).
        arm: (n, k, 3) positions of the robot's chain, base to hand [m].
        fingers: (n, 3, 3) finger tip positions [m].
        objects: name -> (positions (n, 3) [m], quaternions (n, 4) w, x, y, z).
        waypoints: (m, 3) the initial sequence's end-effector waypoints [m]; labels (m,).
        contacts: (time [s], object, force [N]) at each onset of a robot-object contact.
    """

    name: str
    scene: RobotScene
    time: np.ndarray
    arm: np.ndarray
    fingers: np.ndarray
    objects: dict[str, tuple[np.ndarray, np.ndarray]]
    waypoints: np.ndarray
    labels: list[str]
    contacts: list[tuple[float, str, float]]
    verdict: str
    info: str


def verdict_text(row: dict) -> str:
    """One line: strict success, or why not."""
    if row["strict_success"]:
        return "STRICT SUCCESS"
    why = []
    if row["error_horizontal_m"] is None or not row["success"]:
        why.append("target not in the pre-grasp region" if not row["dropped"] else "dropped")
    for key, text in (
        ("dropped", "object(s) off the table"),
        ("boundary", "object(s) over the edge"),
        ("toppled", "obstacle(s) toppled"),
        ("intruders", "obstacle(s) in the hand"),
    ):
        if row[key]:
            why.append(f"{row[key]} {text}")
    if row["target_toppled"]:
        why.append("target knocked over")
    kind = "success (paper's), strict failure" if row["success"] else "FAILURE"
    return f"{kind}: " + "; ".join(dict.fromkeys(why))


def make_view(scene: RobotScene, model: mujoco.MjModel, run: Execution, record: dict) -> DeployView:
    """What the recording draws of one run (its Execution and cache record)."""

    def body(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

    row = record["row"]
    chain = run.xpos[:, [body(n) for n in CHAIN]].copy()
    chain[:, 0, 2] = world.BASE_HEIGHT  # the base body's origin is on the floor: draw its top
    objects = [o.name for o in scene.obstacles] + ["target"]
    info = (
        f"{scene.name} ({scene.condition}), {row['method'].upper()}: {verdict_text(row)}\n\n"
        f"plan: {row['plan']}\n\n"
        f"init {row['init_s']:.2f} s + opt {row['opt_s']:.2f} s ({row['iterations']} iterations)\n"
        f"corridor for the hand: {'yes' if scene.corridor else 'no'} "
        f"({scene.corridor_width:.3f} m)\n"
        f"error to the target: {row['error_horizontal_m']:.3f} m horizontal, "
        f"{row['error_vertical_m']:.3f} m vertical\n"
        f"displaced {row['displaced']}, toppled {row['toppled']}, dropped {row['dropped']}, "
        f"over the edge {row['boundary']}, in the hand {row['intruders']}\n"
        f"robot-object contact steps {row['contact_steps']}, largest force "
        f"{row['max_force_n']:.0f} N, robot-table contact steps {row['table_steps']}"
    )
    return DeployView(
        name=f"{scene.name}_{row['method']}",
        scene=scene,
        time=run.time,
        arm=chain,
        fingers=run.xpos[:, [body(n) for n in FINGERS]],
        objects={n: (run.xpos[:, body(n)], run.xquat[:, body(n)]) for n in objects},
        waypoints=np.asarray(record["waypoints"]),
        labels=list(record["labels"]),
        contacts=run.contacts,
        verdict=verdict_text(row),
        info=info,
    )


def save(path: str | Path, views: list[DeployView]) -> None:
    """Write logs/deploy.rrd: a tab per run (3D view, outcome text, contact log)."""
    tabs = [
        rrb.Horizontal(
            rrb.Spatial3DView(
                origin=f"deploy/{v.name}",
                name=v.name,
                eye_controls=rrb.EyeControls3D(
                    position=(0.9, -0.8, 1.45), look_target=(0.0, 0.35, 0.75), eye_up=(0, 0, 1)
                ),
            ),
            rrb.Vertical(
                rrb.TextDocumentView(origin=f"deploy/{v.name}/info", name="outcome"),
                rrb.TextLogView(origin=f"deploy/{v.name}/events", name="contacts"),
            ),
            column_shares=[3, 1],
            name=v.name,
        )
        for v in views
    ]

    def log(rec):
        for v in views:
            _log(rec, v)

    blueprint = rrb.Blueprint(
        rrb.Tabs(*tabs), rrb.TimePanel(timeline="sim_time"), collapse_panels=False
    )
    rerun_io.save_recording(path, blueprint, log)


def _log(rec: rr.RecordingStream, v: DeployView) -> None:
    """One run: the static scene, then the robot, the objects and the events over time."""
    root, s = f"deploy/{v.name}", v.scene
    w, d, h = s.table_width, s.table_depth, s.table_height
    index = [rr.TimeColumn("sim_time", duration=v.time)]
    rec.log(f"{root}/info", rr.TextDocument(v.info, media_type="text/markdown"), static=True)
    rec.log(
        f"{root}/table",
        rr.Boxes3D(
            centers=[(0, d / 2, h - world.TABLE_TOP / 2)],
            half_sizes=[(w / 2, d / 2, world.TABLE_TOP / 2)],
            colors=[rerun_io.COLORS["table"]],
            fill_mode="solid",
        ),
        static=True,
    )
    rec.log(
        f"{root}/waypoints",
        rr.Points3D(v.waypoints, labels=v.labels, colors=rerun_io.COLORS["keypoint"], radii=0.01),
        static=True,
    )
    rec.log(
        f"{root}/waypoints/path",
        rr.LineStrips3D([v.waypoints], colors=[rerun_io.COLORS["keypoint"]], radii=0.003),
        static=True,
    )
    _log_robot(rec, root, v, index)
    _log_objects(rec, root, v, index)
    _log_events(rec, root, v)


def _log_robot(rec: rr.RecordingStream, root: str, v: DeployView, index) -> None:
    n = len(v.time)
    rec.send_columns(
        f"{root}/robot/arm",
        indexes=index,
        columns=rr.LineStrips3D.columns(
            strips=list(v.arm), colors=np.tile(rerun_io.COLORS["arm"], (n, 1))
        ),
    )
    rec.send_columns(
        f"{root}/robot/base",
        indexes=index,
        columns=rr.Cylinders3D.columns(
            centers=np.column_stack([v.arm[:, 0, :2], v.arm[:, 0, 2] / 2]),
            lengths=v.arm[:, 0, 2],
            radii=np.full(n, world.BASE_RADIUS),
            colors=np.tile((90, 90, 90, 60), (n, 1)),
        ),
    )
    hand = v.arm[:, -1]
    strips = [[hand[k], tip] for k in range(n) for tip in v.fingers[k]]
    rec.send_columns(
        f"{root}/robot/fingers",
        indexes=index,
        columns=rr.LineStrips3D.columns(strips=strips).partition([3] * n),
    )


def _log_objects(rec: rr.RecordingStream, root: str, v: DeployView, index) -> None:
    n, s = len(v.time), v.scene
    shapes = {o.name: o for o in s.obstacles}
    for name, (pos, quat) in v.objects.items():
        quats = np.roll(quat, -1, axis=1)  # MuJoCo wxyz -> rerun xyzw
        o = shapes.get(name)
        if o is None or o.shape == "cylinder":
            length, radius = (
                (TARGET_HEIGHT, TARGET_RADIUS) if o is None else (o.height, o.width / 2)
            )
            colour = rerun_io.COLORS["target" if o is None else "obstacle"]
            columns = rr.Cylinders3D.columns(
                centers=pos,
                quaternions=quats,
                lengths=np.full(n, length),
                radii=np.full(n, radius),
                colors=np.tile(colour, (n, 1)),
            )
        else:
            columns = rr.Boxes3D.columns(
                centers=pos,
                quaternions=quats,
                half_sizes=np.tile([o.width / 2, o.depth / 2, o.height / 2], (n, 1)),
                colors=np.tile(rerun_io.COLORS["obstacle"], (n, 1)),
            )
        kind = rr.Boxes3D if o is not None and o.shape == "box" else rr.Cylinders3D
        rec.log(f"{root}/objects/{name}", kind.from_fields(fill_mode="solid"), static=True)
        rec.send_columns(f"{root}/objects/{name}", indexes=index, columns=columns)


def _log_events(rec: rr.RecordingStream, root: str, v: DeployView) -> None:
    """Each contact's onset (a log line and a marker on the object), then the verdict."""
    n = len(v.time)
    for t, name, force in v.contacts:
        k = int(np.searchsorted(v.time, t))
        k = min(k, n - 1)
        rec.set_time("sim_time", duration=float(t))
        rec.log(
            f"{root}/events",
            rr.TextLog(f"contact {name} ({force:.1f} N)", level="WARN" if force >= 60 else "INFO"),
        )
        rec.log(
            f"{root}/contacts",
            rr.Points3D([v.objects[name][0][k]], colors=[(255, 40, 40, 255)], radii=0.015),
        )
    rec.set_time("sim_time", duration=float(v.time[-1]))
    rec.log(
        f"{root}/events",
        rr.TextLog(v.verdict, level="INFO" if v.verdict.startswith("STRICT") else "ERROR"),
    )
