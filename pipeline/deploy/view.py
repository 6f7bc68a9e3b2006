"""logs/deploy.rrd: robot runs drawn over simulated time (timeline `sim_time`).

MuJoCo's world frame is right-handed and z-up, as rerun's default: drawn as is. Per run: the
table; the robot's own geometry (every visible geom of the base, the arm's links, the hand and
its fingers: MuJoCo's meshes, cylinders and boxes, each in its body's frame, the bodies moving
by their poses); the obstacles and the target at their poses; the initial sequence's
waypoints; the robot's contacts with objects as events (a marker and a log line at each
onset); and the verdict (success, strict success and why).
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
from pipeline.deploy.markdown import NAMES
from pipeline.deploy.outcome import FORCE_LIMIT
from pipeline.deploy.scenes import TARGET_HEIGHT, TARGET_RADIUS, RobotScene
from pipeline.deploy.sto import Execution

ROBOT_COLOUR = (185, 195, 210, 255)  # light against the view's grey background
HAND_COLOUR = (120, 130, 150, 255)


@dataclasses.dataclass(frozen=True)
class Part:
    """One visible robot geom in its body's frame: kind ('mesh' | 'cylinder' | 'box'),
    vertices (n, 3) [m] and triangles (k, 3) of a mesh, or pos (3,), quat (x, y, z, w) and
    size of a primitive (MuJoCo's: radius and half length, or half sizes)."""

    body: str
    kind: str
    vertices: np.ndarray | None = None
    triangles: np.ndarray | None = None
    pos: np.ndarray | None = None
    quat: np.ndarray | None = None
    size: np.ndarray | None = None


def robot_parts(model: mujoco.MjModel) -> list[Part]:
    """Every visible geom of the robot (its base's subtree; groups 0-2: not the grasp
    zones), in its body's frame."""
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
    parts = []
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        if model.body_rootid[b] != base or model.geom_group[g] > 2:
            continue
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, model.geom_quat[g])
        rotation = rotation.reshape(3, 3)
        kind = int(model.geom_type[g])
        if kind == int(mujoco.mjtGeom.mjGEOM_MESH):
            mesh = model.geom_dataid[g]
            v0, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
            f0, nf = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
            vertices = model.mesh_vert[v0 : v0 + nv] @ rotation.T + model.geom_pos[g]
            parts.append(
                Part(
                    name,
                    "mesh",
                    vertices.astype(np.float32),
                    model.mesh_face[f0 : f0 + nf].astype(np.uint32),
                )
            )
        elif kind in (int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_BOX)):
            parts.append(
                Part(
                    name,
                    "cylinder" if kind == int(mujoco.mjtGeom.mjGEOM_CYLINDER) else "box",
                    pos=model.geom_pos[g].copy(),
                    quat=np.roll(model.geom_quat[g], -1),  # wxyz -> xyzw
                    size=model.geom_size[g].copy(),
                )
            )
    return parts


@dataclasses.dataclass(frozen=True)
class DeployView:
    """One robot run.

    Attributes:
        time: simulated time [s], (n,).
        parts: the robot's visible geoms (`robot_parts`).
        bodies: body name -> (positions (n, 3) [m], quaternions (n, 4) w, x, y, z) of every
            robot body that carries a part.
        objects: name -> (positions (n, 3) [m], quaternions (n, 4) w, x, y, z).
        waypoints: (m, 3) the initial sequence's end-effector waypoints [m]; labels (m,).
        contacts: (time [s], object, force [N]) at each onset of a robot-object contact.
    """

    name: str
    method: str
    scene: RobotScene
    time: np.ndarray
    parts: list[Part]
    bodies: dict[str, tuple[np.ndarray, np.ndarray]]
    objects: dict[str, tuple[np.ndarray, np.ndarray]]
    waypoints: np.ndarray
    labels: list[str]
    contacts: list[tuple[float, str, float]]
    verdict: str
    info: str


def verdict_text(row: dict) -> str:
    """One line: clean success, or why not."""
    if row["clean_success"]:
        return "CLEAN SUCCESS"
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
    if row["fixed_steps"]:
        why.append("the robot touched the table")
    if row["max_force_n"] is not None and row["max_force_n"] >= FORCE_LIMIT:
        why.append(f"a push of {row['max_force_n']:.0f} N")
    kind = (
        "strict success, not clean" if row["strict_success"]
        else "success (paper's), strict failure" if row["success"] else "FAILURE"
    )  # fmt: skip
    return f"{kind}: " + "; ".join(dict.fromkeys(why))


def make_view(scene: RobotScene, model: mujoco.MjModel, run: Execution, record: dict) -> DeployView:
    """What the recording draws of one run (its Execution and cache record)."""

    def body(name):
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

    row = record["row"]
    parts = robot_parts(model)
    objects = [o.name for o in scene.obstacles] + ["target"]
    info = (
        f"{scene.name} ({scene.condition}), {row['method'].upper()}: {verdict_text(row)}\n\n"
        f"plan: {row['plan']}\n\n"
        f"{row['steps']:,} simulation steps, {row['iterations']} iterations, "
        f"stopped: {row['stop']}\n"
        f"corridor for the hand: {'yes' if scene.corridor else 'no'} "
        f"({scene.corridor_width:.3f} m)\n"
        f"error to the target: {row['error_horizontal_m']:.3f} m horizontal, "
        f"{row['error_vertical_m']:.3f} m vertical\n"
        f"displaced {row['displaced']}, toppled {row['toppled']}, dropped {row['dropped']}, "
        f"over the edge {row['boundary']}, in the hand {row['intruders']}\n"
        f"robot-object contact steps {row['contact_steps']}, largest force "
        f"{row['max_force_n']:.0f} N, robot-table contact steps {row['fixed_steps']}\n\n"
        "waypoints (magenta, numbered in the scene): "
        + "; ".join(f"{k}. {label}" for k, label in enumerate(record["labels"], start=1))
    )
    return DeployView(
        name=f"{scene.name}_{row['method']}",
        method=row["method"],
        scene=scene,
        time=run.time,
        parts=parts,
        bodies={
            n: (run.xpos[:, body(n)], run.xquat[:, body(n)])
            for n in dict.fromkeys(p.body for p in parts)
        },
        objects={n: (run.xpos[:, body(n)], run.xquat[:, body(n)]) for n in objects},
        waypoints=np.asarray(record["waypoints"]),
        labels=list(record["labels"]),
        contacts=run.contacts,
        verdict=verdict_text(row),
        info=info,
    )


# Display frame of the robot's world [m]: behind and to the right of the robot's base,
# looking at the table's middle, close enough that the table fills the view.
EYE = {"position": (0.45, -0.75, 1.5), "look_target": (-0.1, 0.3, 0.72), "eye_up": (0, 0, 1)}


def save(path: str | Path, views: list[DeployView]) -> None:
    """Write logs/deploy.rrd: a tab per scene, its methods side by side (the 3D view above
    its outcome and contact log)."""
    scenes: dict[str, list[DeployView]] = {}
    for v in views:
        scenes.setdefault(v.scene.name, []).append(v)
    tabs = [
        rrb.Horizontal(
            *(
                rrb.Vertical(
                    rrb.Spatial3DView(
                        origin=f"deploy/{v.name}",
                        name=f"{NAMES.get(v.method, v.method)}: {v.verdict}",
                        eye_controls=rrb.EyeControls3D(**EYE),
                        background=rrb.Background(color=(58, 62, 70)),
                    ),
                    rrb.Tabs(
                        rrb.TextDocumentView(origin=f"deploy/{v.name}/info", name="outcome"),
                        rrb.TextLogView(origin=f"deploy/{v.name}/events", name="contacts"),
                    ),
                    row_shares=[3, 2],
                )
                for v in runs
            ),
            name=name,
        )
        for name, runs in scenes.items()
    ]

    def log(rec):
        for v in views:
            _log(rec, v)

    rerun_io.save_recording(path, rerun_io.blueprint(tabs, "sim_time"), log)


def _log(rec: rr.RecordingStream, v: DeployView) -> None:
    """One run: the static scene, then the robot, the objects and the events over time."""
    root, s = f"deploy/{v.name}", v.scene
    w, d, h = s.table_width, s.table_depth, s.table_height
    index = [rr.TimeColumn("sim_time", duration=v.time)]
    text = v.info.replace("\n", "\n\n")  # each line its own paragraph in Markdown
    rec.log(f"{root}/info", rr.TextDocument(text, media_type="text/markdown"), static=True)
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
        rr.Points3D(
            v.waypoints,
            labels=[str(k) for k in range(1, len(v.labels) + 1)],  # named in the outcome text
            colors=rerun_io.COLORS["keypoint"],
            radii=0.01,
        ),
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
    """Each robot body as an entity whose transform follows the body's pose over time, its
    geoms logged once in the body's frame."""
    for name, (pos, quat) in v.bodies.items():
        path = f"{root}/robot/{name.replace('/', '_')}"
        rec.send_columns(
            path,
            indexes=index,
            columns=rr.Transform3D.columns(translation=pos, quaternion=np.roll(quat, -1, axis=1)),
        )
        colour = HAND_COLOUR if "hand" in name else ROBOT_COLOUR
        for k, part in enumerate(p for p in v.parts if p.body == name):
            if part.kind == "mesh":
                shape = rr.Mesh3D(
                    vertex_positions=part.vertices,
                    triangle_indices=part.triangles,
                    albedo_factor=colour,
                )
            elif part.kind == "cylinder":
                shape = rr.Cylinders3D(
                    centers=[part.pos],
                    quaternions=[part.quat],
                    radii=[part.size[0]],
                    lengths=[2 * part.size[1]],
                    colors=[colour],
                    fill_mode="solid",
                )
            else:
                shape = rr.Boxes3D(
                    centers=[part.pos],
                    quaternions=[part.quat],
                    half_sizes=[part.size],
                    colors=[colour],
                    fill_mode="solid",
                )
            rec.log(f"{path}/geom_{k}", shape, static=True)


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
        label = "target" if o is None else name  # the names the plan's text uses
        rec.log(
            f"{root}/objects/{name}",
            kind.from_fields(fill_mode="solid", labels=[label], show_labels=True),
            static=True,
        )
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
