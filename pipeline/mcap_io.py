"""MCAP copies of the VR tracks in Foxglove's own message types: one file per trial.

This module owns everything MCAP: the schemas, the JSON shapes of the messages and the bulk
writer. Every channel's schema is one of Foxglove's published JSON Schemas
(`pipeline/foxglove_schemas/`, from npm `@foxglove/schemas`), named by its title, encoding
`jsonschema`, messages `json`, so Foxglove's 3D, Log, Plot and Raw Messages panels read them
with no extension. Coordinates are the display frame of `pipeline.display` (right-handed,
z up, metres), the frame `world`.

Files are written in bulk: the JSON documents of a whole channel are assembled by pyarrow
(positions keep their source digits), the message records by numpy, and the structural records
(header, schema, channel, chunk, indexes, statistics, summary, footer) by the `mcap` library's
own record classes. Each file is a standard indexed MCAP with one zstd chunk;
`mcap.reader.make_reader` reads it. log_time and publish_time are the VR session time [ns],
and every message's own `timestamp` is the same instant.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import zlib
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
PROFILE = ""
LIBRARY = "hlp-pipeline mcap_io"
SCHEMA_DIR = Path(__file__).resolve().parent / "foxglove_schemas"

FRAME_TRANSFORMS = "foxglove.FrameTransforms"
SCENE_UPDATE = "foxglove.SceneUpdate"
LOG = "foxglove.Log"
WORLD = "world"  # the root frame: the display frame, fixed to the room
QUATERNION_DIGITS = 7  # quaternion components are written to 1e-7 (about 2e-7 rad)
LOG_LEVELS = {"info": 2, "warning": 3}


@functools.cache
def foxglove_schema(name: str) -> dict:
    """The published JSON Schema of Foxglove message type `name` (e.g. 'foxglove.Log')."""
    return json.loads((SCHEMA_DIR / f"{name.removeprefix('foxglove.')}.json").read_text())


@functools.cache
def _schema_record(schema_id: int, name: str) -> bytes:
    """The MCAP Schema record of Foxglove type `name` (its JSON Schema, minified)."""
    data = json.dumps(foxglove_schema(name), separators=(",", ":")).encode()
    return _record(Schema(id=schema_id, name=name, encoding="jsonschema", data=data))


_MESSAGE_HEADER = np.dtype(
    [
        ("op", "u1"),
        ("len", "<u8"),
        ("channel", "<u2"),
        ("seq", "<u4"),
        ("log", "<u8"),
        ("pub", "<u8"),
    ]
)  # packed: 31 bytes, the fixed part of an MCAP Message record


_INDEX_HEAD = np.dtype(
    [("op", "u1"), ("len", "<u8"), ("channel", "<u2"), ("bytes", "<u4")]
)  # packed: 15 bytes, the fixed part of an MCAP MessageIndex record (before its pairs)


@dataclasses.dataclass(frozen=True)
class Track:
    """One channel: its topic, its Foxglove schema name, sample times and one JSON document
    per sample."""

    topic: str
    schema: str
    log_time_ns: np.ndarray  # uint64, shape (n,)
    payloads: pa.Array  # binary or string, length n


def _join(parts: list) -> pa.Array:
    """Concatenate, element-wise, literal strings and text arrays into one document each."""
    items = [pa.scalar(p) if isinstance(p, str) else p for p in parts]
    return pc.binary_join_element_wise(*items, pa.scalar(""))


def stamp_text(log_time_ns: np.ndarray) -> tuple[pa.Array, pa.Array]:
    """Foxglove `time` fields of each instant [ns]: (sec, nsec) as text arrays."""
    ns = np.asarray(log_time_ns, dtype=np.uint64)
    sec = (ns // np.uint64(1_000_000_000)).astype(np.int64)
    nsec = (ns % np.uint64(1_000_000_000)).astype(np.int64)
    return pc.cast(pa.array(sec), pa.string()), pc.cast(pa.array(nsec), pa.string())


def mantissa_text(values: np.ndarray, digits: int) -> pa.Array:
    """The integers round(values * 10^digits) as text: followed by f"e-{digits}" they are
    JSON numbers ("1257302e-7"), about 3x faster to format than shortest decimal text."""
    mantissa = np.round(np.asarray(values, dtype=np.float64) * 10.0**digits).astype(np.int64)
    return pc.cast(pa.array(mantissa), pa.string())


def vector_text(xyz: list[pa.Array]) -> pa.Array:
    """`Vector3` documents {"x", "y", "z"} from three JSON-number text arrays."""
    return _join(['{"x":', xyz[0], ',"y":', xyz[1], ',"z":', xyz[2], "}"])


def joined(documents: pa.Array, separator: str = ",") -> str:
    """The documents joined into one text, e.g. the items of a JSON list."""
    lists = pa.ListArray.from_arrays(pa.array([0, len(documents)], pa.int32()), documents)
    return pc.binary_join(lists, separator)[0].as_py()


def transform_payloads(
    child_frames: pa.Array,
    stamps: tuple[pa.Array, pa.Array],
    translation: pa.Array,
    rotation: np.ndarray,
) -> pa.Array:
    """`foxglove.FrameTransforms` documents, one transform world -> child frame each.

    Args:
        child_frames: the frame each transform places (strings).
        stamps: (sec, nsec) text arrays of each message's time.
        translation: `Vector3` documents [m], display frame (`vector_text`).
        rotation: (n, 4) unit quaternions (x, y, z, w) in the display frame.
    """
    q = [mantissa_text(rotation[:, i], QUATERNION_DIGITS) for i in range(4)]
    e = f"e-{QUATERNION_DIGITS}"
    return _join(
        [
            '{"transforms":[{"timestamp":{"sec":',
            stamps[0],
            ',"nsec":',
            stamps[1],
            f'}},"parent_frame_id":"{WORLD}","child_frame_id":"',
            child_frames,
            '","translation":',
            translation,
            ',"rotation":{"x":',
            q[0],
            e + ',"y":',
            q[1],
            e + ',"z":',
            q[2],
            e + ',"w":',
            q[3],
            e + "}}]}",
        ]
    )


def stamp(t_ns: int) -> dict:
    """A Foxglove `time` {sec, nsec} of an instant [ns]."""
    return {"sec": int(t_ns) // 1_000_000_000, "nsec": int(t_ns) % 1_000_000_000}


def _stamp_text(t_ns: int) -> str:
    """`stamp(t_ns)` as its JSON text."""
    t = stamp(t_ns)
    return f'{{"sec":{t["sec"]},"nsec":{t["nsec"]}}}'


IDENTITY_POSE = {
    "position": {"x": 0.0, "y": 0.0, "z": 0.0},
    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
}
_PRIMITIVES = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")


def color(rgba_255) -> dict:
    """A Foxglove Color from 0-255 RGBA."""
    r, g, b, a = (float(c) / 255 for c in rgba_255)
    return {"r": r, "g": g, "b": b, "a": a}


def pose(position=(0.0, 0.0, 0.0)) -> dict:
    """A Foxglove Pose at `position` [m], not rotated."""
    x, y, z = (float(v) for v in position)
    return {"position": {"x": x, "y": y, "z": z}, "orientation": IDENTITY_POSE["orientation"]}


def vector(xyz) -> dict:
    x, y, z = (float(v) for v in xyz)
    return {"x": x, "y": y, "z": z}


def entity(
    t_ns: int, entity_id: str, frame_id: str, metadata: dict[str, str], **primitives
) -> dict:
    """A `foxglove.SceneEntity` with every field present: it stays until replaced, and a
    frame other than `world` moves it with that frame's transforms (frame-locked)."""
    unknown = set(primitives) - set(_PRIMITIVES)
    if unknown:
        raise ValueError(f"unknown primitive kinds {sorted(unknown)}; known: {_PRIMITIVES}")
    return {
        "timestamp": stamp(t_ns),
        "frame_id": frame_id,
        "id": entity_id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": frame_id != WORLD,
        "metadata": [{"key": k, "value": str(v)} for k, v in metadata.items()],
        **{kind: list(primitives.get(kind, [])) for kind in _PRIMITIVES},
    }


def scene_update(entities: list[dict]) -> bytes:
    """A `foxglove.SceneUpdate` document adding or replacing `entities`."""
    return json.dumps({"deletions": [], "entities": entities}, separators=(",", ":")).encode()


_ZERO_STAMP = f'"timestamp":{_stamp_text(0)}'  # an entity's first field, at time 0


def entity_text(entity: dict) -> str:
    """An `entity` as JSON text, for `scene_update_text`."""
    return json.dumps(entity, separators=(",", ":"))


def scene_update_text(entities: list[str], t_ns: int) -> bytes:
    """`scene_update` of entities given as texts made at time 0 (`entity_text(entity(0,
    ...))`), each stamped `t_ns` [ns]: the bytes `scene_update` gives for them made at t_ns."""
    at = f'"timestamp":{_stamp_text(t_ns)}'
    items = ",".join(e.replace(_ZERO_STAMP, at, 1) for e in entities)
    return ('{"deletions":[],"entities":[' + items + "]}").encode()


def log_document(t_ns: int, level: str, message: str, name: str) -> bytes:
    """A `foxglove.Log` document; level is 'info' or 'warning'."""
    return (
        f'{{"timestamp":{_stamp_text(t_ns)},"level":{LOG_LEVELS[level]},'
        f'"message":{json.dumps(message)},"name":{json.dumps(name)},"file":"","line":0}}'
    ).encode()


LINE_STRIP, LINE_LIST = 0, 2  # foxglove.LineType


def line(kind: int, points, thickness_m: float, rgba_255) -> dict:
    """A `foxglove.LinePrimitive` in its entity's frame, every field present: `points` are
    `vector` documents (or a placeholder a caller replaces)."""
    return {
        "type": kind,
        "pose": IDENTITY_POSE,
        "thickness": thickness_m,
        "scale_invariant": False,
        "points": points,
        "color": color(rgba_255),
        "colors": [],
        "indices": [],
    }


_STAMP, _POINTS = "<stamp>", "<points>"  # placeholders, replaced by text arrays


def line_strip_payloads(
    entity_id: str,
    stamps: tuple[pa.Array, pa.Array],
    points: list[pa.Array],
    thickness_m: float,
    rgba_255,
) -> pa.Array:
    """`foxglove.SceneUpdate` documents, each replacing entity `entity_id` (frame `world`)
    with one line strip through `points`: per point, its `Vector3` documents [m]. The
    document is `scene_update([entity(...)])`'s, its time and points spliced in as text."""
    before, middle, after = _line_strip_template(entity_id, thickness_m, tuple(rgba_255))
    parts: list = [before + '{"sec":', stamps[0], ',"nsec":', stamps[1], "}" + middle + "["]
    for i, point in enumerate(points):
        parts += [",", point] if i else [point]
    parts.append("]" + after)
    return _join(parts)


@functools.cache
def _line_strip_template(entity_id: str, thickness_m: float, rgba_255: tuple) -> tuple[str, ...]:
    """`line_strip_payloads`' document as the text before its time, between its time and
    points, and after its points."""
    strip = line(LINE_STRIP, _POINTS, thickness_m, rgba_255)
    template = scene_update(
        [{**entity(0, entity_id, WORLD, {}, lines=[strip]), "timestamp": _STAMP}]
    )
    before, rest = template.decode().split(f'"{_STAMP}"')
    middle, after = rest.split(f'"{_POINTS}"')
    return before, middle, after


def seconds_to_ns(seconds: np.ndarray) -> np.ndarray:
    """VR time [s] -> MCAP time [ns] (uint64, rounded)."""
    return np.round(np.asarray(seconds, dtype=np.float64) * 1e9).astype(np.uint64)


def _record(record) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


def _message_records(tracks: list[Track]) -> tuple[pa.Array, np.ndarray, np.ndarray]:
    """All message records in time order, with the channel id and log time of each."""
    sizes = [len(t.payloads) for t in tracks]
    n = sum(sizes)
    payloads = pa.concat_arrays([t.payloads.view(pa.binary()) for t in tracks])
    lengths = pc.binary_length(payloads).to_numpy(zero_copy_only=False).astype(np.uint64)
    channel = np.repeat(np.arange(1, len(tracks) + 1, dtype=np.uint16), sizes)
    time = np.concatenate([t.log_time_ns for t in tracks]).astype(np.uint64)
    head = np.empty(n, dtype=_MESSAGE_HEADER)
    head["op"] = Opcode.MESSAGE
    head["len"] = lengths + 22
    head["channel"] = channel
    head["seq"] = np.concatenate([np.arange(k, dtype=np.uint32) for k in sizes])
    head["log"] = time
    head["pub"] = time
    head_arr = pa.Array.from_buffers(
        pa.binary(_MESSAGE_HEADER.itemsize), n, [None, pa.py_buffer(head.tobytes())]
    ).cast(pa.binary())
    records = pc.binary_join_element_wise(head_arr, payloads, pa.scalar(b""))
    order = np.lexsort((channel, time))
    return records.take(pa.array(order)), channel[order], time[order]


def write_mcap(
    path: str | Path,
    tracks: list[Track],
    metadata: dict[str, dict[str, str]],
    compression: str = "zstd",
    level: int = 1,
) -> int:
    """Write one indexed MCAP file; return the number of messages written.

    Args:
        path: output file.
        tracks: one channel each, topics unique; each names its Foxglove schema.
        metadata: MCAP metadata records, name -> string map.
        compression: "zstd" or "" for the single chunk.
        level: zstd level.
    """
    names = list(dict.fromkeys(t.schema for t in tracks))
    schemas = b"".join(_schema_record(i, n) for i, n in enumerate(names, start=1))
    records, record_channels, record_times = _message_records(tracks)
    offsets = np.asarray(records.buffers()[1]).view(np.int32)[
        records.offset : records.offset + len(records) + 1
    ]
    data = records.buffers()[2].to_pybytes()[offsets[0] : offsets[-1]]
    channel_records = b"".join(
        _channel_record(i, names.index(t.schema) + 1, t.topic)
        for i, t in enumerate(tracks, start=1)
    )
    prefix = schemas + channel_records
    chunk_body = prefix + data
    msg_offsets = (offsets[:-1] - offsets[0] + len(prefix)).astype(np.uint64)

    t0 = int(record_times[0]) if len(record_times) else 0
    t1 = int(record_times[-1]) if len(record_times) else 0
    compressed = (
        zstandard.ZstdCompressor(level=level).compress(chunk_body)
        if compression == "zstd"
        else chunk_body
    )
    chunk = _record(
        Chunk(
            message_start_time=t0,
            message_end_time=t1,
            uncompressed_size=len(chunk_body),
            uncompressed_crc=zlib.crc32(chunk_body),
            compression=compression,
            data=compressed,
        )
    )
    out = bytearray(MAGIC)
    out += _record(Header(profile=PROFILE, library=LIBRARY))
    chunk_start = len(out)
    out += chunk

    index_start = len(out)
    index_offsets = _message_indexes(out, len(tracks), record_channels, record_times, msg_offsets)
    index_length = len(out) - index_start

    metadata_indexes = []
    for name, values in metadata.items():
        rec = _record(Metadata(name=name, metadata=dict(values)))
        metadata_indexes.append(MetadataIndex(offset=len(out), length=len(rec), name=name))
        out += rec
    out += _record(DataEnd(data_section_crc=0))

    stats = Statistics(
        message_count=len(records),
        schema_count=len(names),
        channel_count=len(tracks),
        attachment_count=0,
        metadata_count=len(metadata),
        chunk_count=1,
        message_start_time=t0,
        message_end_time=t1,
        channel_message_counts={i: len(t.payloads) for i, t in enumerate(tracks, start=1)},
    )
    chunk_index = ChunkIndex(
        message_start_time=t0,
        message_end_time=t1,
        chunk_start_offset=chunk_start,
        chunk_length=len(chunk),
        message_index_offsets=index_offsets,
        message_index_length=index_length,
        compression=compression,
        compressed_size=len(compressed),
        uncompressed_size=len(chunk_body),
    )
    _summary_and_footer(out, schemas, channel_records, stats, chunk_index, metadata_indexes)
    out += MAGIC
    Path(path).write_bytes(bytes(out))
    return len(records)


@functools.cache
def _channel_record(channel_id: int, schema_id: int, topic: str) -> bytes:
    """The MCAP Channel record of one topic (JSON messages, frame `world`)."""
    channel = Channel(
        id=channel_id,
        schema_id=schema_id,
        topic=topic,
        message_encoding="json",
        metadata={"frame": WORLD},
    )
    return _record(channel)


def _message_indexes(out: bytearray, n_channels: int, record_channels, record_times, msg_offsets):
    """Append one message index record per channel 1..n_channels ((log_time, offset-in-chunk)
    pairs, in the records' order); return channel id -> the record's offset."""
    by_channel = np.argsort(record_channels, kind="stable")  # each channel's records, in order
    pairs = np.empty((len(by_channel), 2), dtype="<u8")
    pairs[:, 0] = record_times[by_channel]
    pairs[:, 1] = msg_offsets[by_channel]
    ends = np.searchsorted(record_channels[by_channel], np.arange(1, n_channels + 1), "right")
    index_offsets: dict[int, int] = {}
    start = 0
    for channel_id, end in enumerate(ends.tolist(), start=1):
        body = pairs[start:end].tobytes()
        start = end
        index_offsets[channel_id] = len(out)
        head = np.array(
            [(Opcode.MESSAGE_INDEX, 2 + 4 + len(body), channel_id, len(body))], _INDEX_HEAD
        )
        out += head.tobytes()
        out += body
    return index_offsets


def _summary_and_footer(
    out: bytearray, schemas: bytes, channels: bytes, stats, chunk_index, metadata_indexes
):
    """Append the summary section (schema and channel records, statistics, chunk and
    metadata indexes), its offsets and the footer, whose CRC covers the summary."""
    summary_start = len(out)
    groups: list[tuple[int, bytes]] = [
        (Opcode.SCHEMA, schemas),
        (Opcode.CHANNEL, channels),
        (Opcode.STATISTICS, _record(stats)),
        (Opcode.CHUNK_INDEX, _record(chunk_index)),
        (Opcode.METADATA_INDEX, b"".join(_record(m) for m in metadata_indexes)),
    ]
    group_offsets = []
    for opcode, blob in groups:
        if blob:
            group_offsets.append(SummaryOffset(opcode, len(out), len(blob)))
            out += blob
    summary_offset_start = len(out)
    for so in group_offsets:
        out += _record(so)
    # Footer: summary CRC covers summary start .. the footer's own fields before the CRC.
    footer_head = bytes([Opcode.FOOTER]) + np.array([8 + 8 + 4], "<u8").tobytes()
    footer_head += np.array([summary_start, summary_offset_start], "<u8").tobytes()
    crc = zlib.crc32(bytes(out[summary_start:]) + footer_head)
    out += _record(Footer(summary_start, summary_offset_start, crc))
