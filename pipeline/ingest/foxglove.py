"""A trial's MCAP channels, in Foxglove's message types, so its 3D panel plays the trial.

Channels (frame `world`: the display frame of `pipeline.display`, metres):
    /<body>  foxglove.FrameTransforms  world -> <body> for the arm's trackers (hand, wrist,
             elbow, shoulder: every sample), the target and the obstacles (only the samples
             that begin or end a change: Foxglove holds and interpolates between transforms,
             so a still object needs two, not one a sample)
    /scene   foxglove.SceneUpdate      once, at the first sample: the table, walls, start and
             end in `world`; the target (cylinder), obstacles (boxes) and arm joints (spheres)
             locked to their bodies' frames, so they follow the tracks; the hand's path; a label
    /arm     foxglove.SceneUpdate      every sample: the arm's links, shoulder-elbow-wrist-hand
    /log     foxglove.Log              the trial (first sample), each interaction-log event (at
             its start) and the outcome (last sample)
"""

from __future__ import annotations

import functools

import numpy as np
import pyarrow as pa

from pipeline import mcap_io
from pipeline.dataset import OBJECTS, TRACKERS, display_name
from pipeline.display import COLORS, display_quaternions, extent_to_display, to_display

ARM = ("shoulder", "elbow", "wrist", "hand")
JOINT_DIAMETER_M = 0.024
LINK_THICKNESS_M = 0.01
PATH_THICKNESS_M = 0.003
EDGE_THICKNESS_M = 0.002
_HAND_PATH = "<hand path>"
DISPLAY_POSITION = ("pos_x", "pos_z", "pos_y")  # display x, y, z = Unity x, z, y


class MovementDocuments:
    """The FrameTransforms documents and position texts of a participant's parsed movement
    rows, made in bulk: one pyarrow join for the whole participant, sliced per trial.

    Args:
        text: the parsed rows as text (time, pos_x, pos_y, pos_z, rot_x, rot_y, rot_z).
        time_s: VR time of each row [s], (n,).
        pose: (n, 6) Unity position [m] and Euler angles [deg] of each row.
        parts: per movement file, (start, rows) into the rows, or None (not parsed).
        keys: per movement file, its body key (frame name).
    """

    def __init__(self, text: pa.Table, time_s, pose, parts: list, keys: list[str]):
        n = len(time_s)
        code = np.full(n, -1, dtype=np.int32)  # the row's frame
        file = np.full(n, -1, dtype=np.int64)  # the row's file
        frames = sorted(set(keys))
        for i, (part, key) in enumerate(zip(parts, keys, strict=True)):
            if part is not None:
                code[part[0] : part[0] + part[1]] = frames.index(key)
                file[part[0] : part[0] + part[1]] = i
        still = np.zeros(n, dtype=bool)  # row equals the previous row of the same file
        if n > 1:
            still[1:] = (pose[1:] == pose[:-1]).all(axis=1) & (file[1:] == file[:-1])
        held = still & np.append(still[1:], False)  # ... and the next equals it too
        for part, key in zip(parts, keys, strict=True):
            if part is not None and key in TRACKERS.values():
                held[part[0] : part[0] + part[1]] = False
        self.kept = np.flatnonzero(~held)  # the rows written; the rest are held
        self.time_ns = mcap_io.seconds_to_ns(time_s[self.kept])
        take = pa.array(self.kept)
        self.points = mcap_io.vector_text(
            [text.column(c).take(take).combine_chunks() for c in DISPLAY_POSITION]
        )
        frame = pa.DictionaryArray.from_arrays(pa.array(code[self.kept]), pa.array(frames))
        self.stamps = mcap_io.stamp_text(self.time_ns)
        self.transforms = mcap_io.transform_payloads(
            frame.cast(pa.string()),
            self.stamps,
            self.points,
            display_quaternions(pose[self.kept, 3:6]),
        )

    def span(self, start: int, rows: int) -> tuple[int, int]:
        """The kept rows [lo, hi) of a file's rows [start, start + rows)."""
        lo, hi = np.searchsorted(self.kept, [start, start + rows])
        return int(lo), int(hi)


def trial_channels(
    docs: MovementDocuments,
    parts: dict[str, tuple[int, int]],
    grid: list[dict],
    scene: list[dict],
    events: list[dict],
    row: dict,
) -> tuple[list[mcap_io.Track], int]:
    """The trial's channels, and the number of its samples held rather than written.

    Args:
        docs: the participant's movement documents.
        parts: body key -> (start, rows) of the trial's movement file in the parsed rows.
        grid, scene, events: the trial's layout rows and interaction-log rows.
        row: the trial's row of trials.parquet.
    """
    tracks, held = [], 0
    spans = {}
    for key, (start, m) in parts.items():
        lo, hi = spans[key] = docs.span(start, m)
        held += m - (hi - lo)
        tracks.append(
            mcap_io.Track(
                f"/{key}",
                mcap_io.FRAME_TRANSFORMS,
                docs.time_ns[lo:hi],
                docs.transforms.slice(lo, hi - lo),
            )
        )
    lo, hi = spans["hand"]
    arm_time = docs.time_ns[lo:hi]
    joints = [docs.points.slice(spans[j][0], hi - lo) for j in ARM]
    stamps = [s.slice(lo, hi - lo) for s in docs.stamps]
    lines = mcap_io.line_strip_payloads("arm", stamps, joints, LINK_THICKNESS_M, COLORS["arm"])
    tracks.append(mcap_io.Track("/arm", mcap_io.SCENE_UPDATE, arm_time, lines))
    t0, t1 = int(arm_time[0]), int(arm_time[-1])
    hand = mcap_io.joined(docs.points.slice(lo, hi - lo))
    layout = _scene(t0, hand, grid, scene, row)
    tracks.append(_document_track("/scene", mcap_io.SCENE_UPDATE, [(t0, layout)]))
    tracks.append(_document_track("/log", mcap_io.LOG, _log(t0, t1, events, row)))
    return tracks, held


def _document_track(topic: str, schema: str, documents: list[tuple[int, bytes]]) -> mcap_io.Track:
    times = np.array([t for t, _ in documents], dtype=np.uint64)
    order = np.argsort(times, kind="stable")
    return mcap_io.Track(
        topic, schema, times[order], pa.array([documents[i][1] for i in order], pa.binary())
    )


def _cube(position, size, rgba) -> dict:
    return {
        "pose": mcap_io.pose(position),
        "size": mcap_io.vector(size),
        "color": mcap_io.color(rgba),
    }


_CORNERS = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1).T
_EDGE_ENDS = [  # the corners of each of a box's 12 edges, in pairs
    k
    for i in range(8)
    for j in range(i + 1, 8)
    if (_CORNERS[i] != _CORNERS[j]).sum() == 1
    for k in (i, j)
]


def _edges(centre, size, rgba) -> dict:
    """A box's 12 edges as a LINE_LIST primitive [m]."""
    points = np.asarray(centre) + _CORNERS * np.asarray(size) / 2
    ends = [{"x": x, "y": y, "z": z} for x, y, z in points[_EDGE_ENDS].tolist()]
    return mcap_io.line(mcap_io.LINE_LIST, ends, EDGE_THICKNESS_M, rgba)


def _scene(t0: int, hand_path: str, grid, scene, row) -> bytes:
    """The one SceneUpdate of the trial's layout, objects and arm joints."""
    layout_keys = ("width", "height", "depth")
    entities = [
        _layout_entity(r["kind"], r["object"], *(repr(r[k]) for k in ("x", "y", "z", *layout_keys)))
        for r in scene
    ]
    entities += [
        _body_entity(r["object"], r["kind"], *(repr(r[k]) for k in layout_keys)) for r in grid
    ]
    entities += _arm_entities()
    table = next((r for r in scene if r["kind"] == "table"), None)
    if table is not None:
        label = {
            "pose": mcap_io.pose(to_display([table["x"], table["y"] + 0.3, table["z"]])),
            "billboard": True,
            "font_size": 14.0,
            "scale_invariant": True,
            "color": mcap_io.color((255, 255, 255, 255)),
            "text": _title(row),
        }
        entities.append(
            mcap_io.entity_text(mcap_io.entity(0, "label", mcap_io.WORLD, {}, texts=[label]))
        )
    # The hand's path (hundreds of points) goes in as text, the digits its tracker wrote.
    document = mcap_io.scene_update_text(entities, t0)
    return document.replace(f'"{_HAND_PATH}"'.encode(), f"[{hand_path}]".encode(), 1)


# A trial's entities repeat from trial to trial (the room, the objects' sizes), so their texts
# are made once. Each is keyed by its values' repr: -0.0 and 0.0 are equal floats (one cache
# entry) but are written differently.


@functools.lru_cache(maxsize=4096)
def _layout_entity(kind: str, name: str, x: str, y: str, z: str, w: str, h: str, d: str) -> str:
    """A scene item (table, wall, start, end) in `world`: its entity's text at time 0.
    Position and extents [m] as the repr of their Unity values."""
    x, y, z, w, h, d = (float(v) for v in (x, y, z, w, h, d))
    meta = {"object": name, "kind": kind}
    if kind == "table":
        height = max(h, 0.005)
        centre = to_display([x, y - height / 2, z])
        size = extent_to_display(w, height, d)
    else:
        centre = to_display([x, y, z])
        size = extent_to_display(w, h, d)
    if kind == "boundary":  # a wireframe, as in the rerun recording: the walls see-through
        prim = {"lines": [_edges(centre, size, (*COLORS[kind][:3], 255))]}
    else:
        prim = {"cubes": [_cube(centre, size, COLORS[kind])]}
    return mcap_io.entity_text(mcap_io.entity(0, name, mcap_io.WORLD, meta, **prim))


@functools.lru_cache(maxsize=4096)
def _body_entity(name: str, kind: str, w: str, h: str, d: str) -> str:
    """The target (cylinder) or an obstacle (box), locked to its body's frame: its entity's
    text at time 0. Extents [m] as the repr of their Unity values."""
    size = extent_to_display(float(w), float(h), float(d))
    meta = {"object": name, "kind": kind}
    if kind == "target":
        prim = {
            "cylinders": [
                {
                    "pose": mcap_io.pose(),
                    "size": mcap_io.vector(size),
                    "bottom_scale": 1.0,
                    "top_scale": 1.0,
                    "color": mcap_io.color(COLORS["target"]),
                }
            ]
        }
    else:
        prim = {"cubes": [_cube((0, 0, 0), size, COLORS["obstacle"])]}
    return mcap_io.entity_text(mcap_io.entity(0, name, OBJECTS[name], meta, **prim))


@functools.cache
def _arm_entities() -> tuple[str, ...]:
    """The arm's joints (spheres locked to their frames) and the hand's path (its points a
    placeholder): their entities' texts at time 0."""
    d = JOINT_DIAMETER_M
    entities = []
    for joint in ARM:
        sphere = {
            "pose": mcap_io.pose(),
            "size": mcap_io.vector((d, d, d)),
            "color": mcap_io.color(COLORS["arm"]),
        }
        entities.append(
            mcap_io.entity(0, f"joint_{joint}", joint, {"body": joint}, spheres=[sphere])
        )
    path = mcap_io.line(mcap_io.LINE_STRIP, _HAND_PATH, PATH_THICKNESS_M, COLORS["hand_path"])
    entities.append(mcap_io.entity(0, "hand_path", mcap_io.WORLD, {"body": "hand"}, lines=[path]))
    return tuple(mcap_io.entity_text(e) for e in entities)


def _title(row: dict) -> str:
    parts = [row["participant"], f"T{row['trial']:03d}", row["block"], row["trial_type"]]
    return " · ".join(str(p) for p in [*parts, row["outcome"]] if p is not None)


def _log(t0: int, t1: int, events: list[dict], row: dict) -> list[tuple[int, bytes]]:
    """The trial line, one line per interaction-log event, and the outcome."""
    docs = [(t0, mcap_io.log_document(t0, "info", f"trial {_title(row)}", "trial"))]
    starts = mcap_io.seconds_to_ns(np.array([e["start_time"] for e in events], dtype=float))
    for e, t in zip(events, starts.tolist(), strict=True):
        end = "open" if e["end_time"] is None else f"{e['end_time']:.4f} s"
        text = (
            f"{e['dominant_object']} {e['interaction_type']} "
            f"{display_name(e['non_dominant_object'])} ({e['start_time']:.4f} s to {end})"
        )
        docs.append((t, mcap_io.log_document(t, "info", text, "interaction_log")))
    level = "info" if row["outcome"] == "Success" else "warning"
    docs.append((t1, mcap_io.log_document(t1, level, f"outcome {row['outcome']}", "trial")))
    return docs
