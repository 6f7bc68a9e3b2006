"""MCAP copies read back with the mcap library's own reader and checked as Foxglove reads them:
Foxglove's published schemas, every message valid, a transform tree that reaches every entity,
and the values of the frames table."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pytest
from hypothesis import given
from hypothesis import strategies as st
from mcap.reader import NonSeekingReader, make_reader
from scipy.spatial.transform import Rotation

from pipeline import mcap_io
from pipeline.dataset import BODY_KEYS, POSE_FIELDS
from pipeline.ingest import foxglove
from pipeline.ingested import trial_frames as read_trial_frames
from pipeline.mcap_check import check_file

SWAP = np.array([[1.0, 0, 0], [0, 0, 1], [0, 1, 0]])  # Unity <-> display


def _read_all(path):
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        messages = [
            (ch.topic, m.log_time, json.loads(m.data)) for _, ch, m in reader.iter_messages()
        ]
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return summary, messages, metadata


@pytest.fixture(scope="module")
def t025(sample_ingest):
    summary, messages, metadata = _read_all(sample_ingest / "mcap" / "sub_01" / "T025.mcap")
    by_topic: dict[str, list] = {}
    for topic, t, doc in messages:
        by_topic.setdefault(topic, []).append((t, doc))
    frames = read_trial_frames(sample_ingest, "sub_01", 25)
    return summary, by_topic, metadata, frames


def test_every_channel_is_a_published_foxglove_schema_and_every_message_valid(sample_ingest):
    check = check_file(sample_ingest / "mcap" / "sub_01" / "T025.mcap")
    assert check.problems == []
    assert check.validated == check.messages == 3847
    assert check.display_frame == "world"
    bodies = {"hand", "wrist", "elbow", "shoulder", "target"}
    assert bodies <= set(check.frames)
    assert {check.channels[f"/{b}"] for b in bodies} == {"foxglove.FrameTransforms"}
    assert check.channels["/scene"] == check.channels["/arm"] == "foxglove.SceneUpdate"
    assert check.channels["/log"] == "foxglove.Log"
    with open(sample_ingest / "mcap" / "sub_01" / "T025.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    for schema in summary.schemas.values():
        assert schema.encoding == "jsonschema"
        assert json.loads(schema.data) == mcap_io.foxglove_schema(schema.name)
        assert json.loads(schema.data)["title"] == schema.name
    assert {c.message_encoding for c in summary.channels.values()} == {"json"}


def _held(times, docs, at):
    """The last transform at or before each instant `at` (Foxglove holds between two equal
    transforms): translations (n, 3) and quaternions (n, 4)."""
    i = np.searchsorted(times, at, side="right") - 1
    assert (i >= 0).all()
    tr = np.array([[d["translation"][k] for k in "xyz"] for d in docs])
    q = np.array([[d["rotation"][k] for k in "xyzw"] for d in docs])
    return tr[i], q[i]


def test_transforms_reproduce_every_sample_of_the_frames_table(t025):
    _, by_topic, _, frames = t025
    time_ns = mcap_io.seconds_to_ns(frames.column("time").to_numpy())
    for body in BODY_KEYS:
        cols = np.column_stack(
            [frames.column(f"{body}_{f}").to_numpy(zero_copy_only=False) for f in POSE_FIELDS]
        ).astype(float)
        present = ~np.isnan(cols).any(axis=1)
        msgs = by_topic[f"/{body}"]
        times = np.array([t for t, _ in msgs], dtype=np.uint64)
        docs = [d["transforms"][0] for _, d in msgs]
        assert {d["child_frame_id"] for d in docs} == {body}
        assert {d["parent_frame_id"] for d in docs} == {"world"}
        stamps = [d["timestamp"]["sec"] * 10**9 + d["timestamp"]["nsec"] for d in docs]
        assert stamps == times.tolist()
        translation, quaternion = _held(times, docs, time_ns[present])
        # Positions: the source digits, in the display frame (x, z, y).
        assert np.array_equal(translation, cols[present][:, [0, 2, 1]])
        # Rotations: the Unity Euler rotation conjugated into the display frame.
        euler = cols[present][:, 3:6]
        unity = Rotation.from_euler("YXZ", euler[:, [1, 0, 2]], degrees=True).as_matrix()
        got = Rotation.from_quat(quaternion).as_matrix()
        assert np.abs(got - SWAP @ unity @ SWAP).max() < 1e-6
        if body in ("hand", "wrist", "elbow", "shoulder"):
            assert len(msgs) == len(time_ns) == 665  # every tracker sample
    # A still obstacle needs only the two ends of its stillness.
    assert len(by_topic["/obstacle_med"]) == 2


def test_scene_arm_and_log(t025, sample_ingest):
    _, by_topic, metadata, frames = t025
    ((t0, scene),) = by_topic["/scene"]
    assert t0 == mcap_io.seconds_to_ns(frames.column("time").to_numpy())[0]
    entities = {e["id"]: e for e in scene["entities"]}
    assert {"TableTop", "StartPoint", "EndPoint", "Target", "FailOnTouchObstacleMed-1"} <= set(
        entities
    )
    target = entities["Target"]
    assert target["frame_id"] == "target" and target["frame_locked"] is True
    (cylinder,) = target["cylinders"]
    assert cylinder["size"]["z"] == pytest.approx(0.08541586, abs=1e-7)  # the can's height
    (walls,) = entities["BackBoundary"]["lines"]  # a wireframe: 12 edges
    assert walls["type"] == 2 and len(walls["points"]) == 24
    assert entities["TableTop"]["frame_id"] == "world"
    assert entities["TableTop"]["frame_locked"] is False
    (path,) = entities["hand_path"]["lines"]
    hand = np.column_stack([frames.column(f"hand_pos_{a}").to_numpy() for a in "xzy"])
    assert np.array_equal([[p[k] for k in "xyz"] for p in path["points"]], hand)
    arm = by_topic["/arm"]
    assert len(arm) == 665
    (strip,) = arm[100][1]["entities"][0]["lines"]
    shoulder = [frames.column(f"shoulder_pos_{a}")[100].as_py() for a in "xzy"]
    assert [strip["points"][0][k] for k in "xyz"] == shoulder
    logs = by_topic["/log"]
    assert len(logs) == 1 + 48 + 1  # the trial, the interaction log's 48 events, the outcome
    assert logs[-1][1]["message"] == "outcome Success" and logs[-1][1]["level"] == 2
    assert "Pushed Long" in logs[1][1]["message"]
    assert metadata["trial"]["participant"] == "sub_01" and metadata["trial"]["trial"] == "25"
    assert json.loads(metadata["scene"]["grid_objects_layout"])[0]["object"] == "Target"
    assert len(json.loads(metadata["interaction_log"]["events"])) == 48


def test_every_ok_trial_has_a_valid_mcap_and_counts_reconcile(sample_ingest):
    report = json.loads((sample_ingest / "report.json").read_text())
    files = sorted((sample_ingest / "mcap").glob("*/*.mcap"))
    assert len(files) == report["trials_ok"] == report["mcap_files"]
    # Every pose sample read is a transform written or a sample held between two equal ones.
    assert report["mcap_transforms"] + report["mcap_samples_held"] == report["samples_read"]
    assert report["mcap_samples_held"] > 0
    messages = 0
    for path in files:
        check = check_file(path, every=25)
        assert check.problems == [], path
        messages += check.messages
    assert messages == report["mcap_messages"]
    with open(files[-1], "rb") as f:  # linear read, no index
        n = sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages())
    assert n > 0


def _transform(t_ns: int, child: str, **drop) -> bytes:
    doc = {
        "transforms": [
            {
                "timestamp": mcap_io.stamp(t_ns),
                "parent_frame_id": "world",
                "child_frame_id": child,
                "translation": {"x": 0.0, "y": 0.0, "z": 0.0},
                "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
            }
        ]
    }
    for key in drop:
        del doc["transforms"][0][key]
    return json.dumps(doc).encode()


def _track(topic, schema, docs: list[tuple[int, bytes]]):
    times = np.array([t for t, _ in docs], dtype=np.uint64)
    return mcap_io.Track(topic, schema, times, pa.array([d for _, d in docs], pa.binary()))


def test_the_check_finds_what_foxglove_would_not_draw(tmp_path):
    """A case where the answer is known: a transform without rotation, an entity in a frame
    no transform reaches, one locked to a frame before its first transform, a wrong time."""
    box = mcap_io.entity(
        2_000, "box", "a", {}, cubes=[{"pose": mcap_io.pose(), "size": mcap_io.vector((1, 1, 1)),
                                       "color": mcap_io.color((1, 2, 3, 255))}]
    )  # fmt: skip
    lost = {**box, "id": "lost", "frame_id": "nowhere", "frame_locked": False}
    tracks = [
        _track("/a", mcap_io.FRAME_TRANSFORMS, [(5_000, _transform(5_000, "a"))]),
        _track("/b", mcap_io.FRAME_TRANSFORMS, [(1_000, _transform(1_000, "b", rotation=1))]),
        _track("/scene", mcap_io.SCENE_UPDATE, [(2_000, mcap_io.scene_update([box, lost]))]),
        _track("/log", mcap_io.LOG, [(3_000, mcap_io.log_document(2_999, "info", "x", "y"))]),
    ]
    path = tmp_path / "bad.mcap"
    mcap_io.write_mcap(path, tracks, {}, compression="")
    problems = "\n".join(check_file(path).problems)
    assert "/b message 0: 'rotation' is a required property" in problems
    assert "frame 'nowhere' has no transform path to 'world'" in problems
    assert "frame 'a' has no transform at or before 2000" in problems
    assert "/log message 0: timestamp" in problems and "is not its log time" in problems
    good = tmp_path / "good.mcap"
    mcap_io.write_mcap(
        good,
        [*tracks[:1], _track("/s", mcap_io.SCENE_UPDATE, [(6000, mcap_io.scene_update([]))])],
        {},
    )
    assert check_file(good).problems == []


def test_writer_round_trip_uncompressed(tmp_path):
    docs = [
        (1_500_000_000, _transform(1_500_000_000, "a")),
        (1_600_000_000, _transform(1_600_000_000, "a")),
    ]
    path = tmp_path / "a.mcap"
    track = _track("/a", mcap_io.FRAME_TRANSFORMS, docs)
    assert mcap_io.write_mcap(path, [track], {"m": {"k": "v"}}, compression="") == 2
    summary, messages, metadata = _read_all(path)
    assert [m[1] for m in messages] == [1_500_000_000, 1_600_000_000]
    assert messages[1][2]["transforms"][0]["timestamp"] == {"sec": 1, "nsec": 600_000_000}
    assert metadata == {"m": {"k": "v"}}
    assert summary.statistics.channel_message_counts == {1: 2}
    assert [s.name for s in summary.schemas.values()] == ["foxglove.FrameTransforms"]


def test_mantissa_text_makes_json_numbers():
    text = mcap_io.mantissa_text(np.array([0.1257302, -1.0, 0.0, 1e-9]), 7)
    numbers = [json.loads(t + "e-7") for t in text.to_pylist()]
    assert numbers == pytest.approx([0.1257302, -1.0, 0, 0])


def test_check_mcap_reports_an_unreadable_file_and_refuses_a_missing_path(tmp_path, capsys):
    from pipeline.cli import main

    good = tmp_path / "good.mcap"
    mcap_io.write_mcap(
        good, [_track("/a", mcap_io.FRAME_TRANSFORMS, [(5, _transform(5, "a"))])], {}
    )
    (tmp_path / "cut.mcap").write_bytes(good.read_bytes()[:200])  # truncated
    assert main(["check-mcap", str(tmp_path), "--workers", "1", "--quiet"]) == 1
    captured = capsys.readouterr()
    assert "cut.mcap: cannot be read as MCAP" in captured.out
    assert "1 of 2 files" in captured.err
    assert main(["check-mcap", str(tmp_path / "nowhere")]) == 2
    assert "nowhere does not exist" in capsys.readouterr().err
    (tmp_path / "cut.mcap").unlink()
    (tmp_path / "folder.mcap").mkdir()  # a folder named like a file is not read as one
    assert main(["check-mcap", str(tmp_path), "--workers", "1", "--quiet"]) == 0
    for bad in (["--every", "0"], ["--full", "-1"], ["--workers", "0"]):
        assert main(["check-mcap", str(tmp_path), *bad]) == 2
        assert "expected" in capsys.readouterr().err


@given(
    st.integers(0, 2**40),
    st.lists(
        st.tuples(st.text(max_size=8), st.floats(allow_nan=False), st.floats(-1, 1)), max_size=4
    ),
)
def test_entities_made_once_and_stamped_are_the_documents_made_at_that_time(t_ns, items):
    def make(t, name, x, y):
        cube = {
            "pose": mcap_io.pose((x, y, -0.0)),
            "size": mcap_io.vector((1, 2, 3)),
            "color": mcap_io.color((1, 2, 3, 4)),
        }
        return mcap_io.entity(t, name, mcap_io.WORLD, {"object": name}, cubes=[cube])

    texts = [mcap_io.entity_text(make(0, *item)) for item in items]
    made_then = mcap_io.scene_update([make(t_ns, *item) for item in items])
    assert mcap_io.scene_update_text(texts, t_ns) == made_then


def test_a_trials_scene_entities_tell_minus_zero_from_zero():
    row = {"participant": "sub_01", "trial": 1, "block": "structured", "trial_type": "x",
           "outcome": "Success"}  # fmt: skip
    item = {"kind": "start", "object": "StartPoint", "x": 0.0, "y": 0.5, "z": 0.1,
            "width": 0.1, "height": 0.1, "depth": 0.1}  # fmt: skip
    documents = [
        foxglove._scene(5, "", [], [{**item, "x": x}], row) for x in (0.0, -0.0, 0.0)
    ]  # the second would be the first's cached text if -0.0 and 0.0 shared an entry
    assert documents[0] == documents[2] != documents[1]
    assert json.loads(documents[1])["entities"][0]["cubes"][0]["pose"]["position"]["x"] == 0.0
    assert b'"x":-0.0' in documents[1]
