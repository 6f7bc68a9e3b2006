"""MCAP copies of the VR tracks: one file per trial, one JSON channel per tracker and object.

This module owns everything MCAP. Files are written in bulk: the JSON documents of a whole
channel are assembled by pyarrow from the validated CSV text (so numbers keep their source
digits), the message records by numpy, and the structural records (header, schema, channel,
chunk, indexes, statistics, summary, footer) by the `mcap` library's own record classes. Each
file is a standard indexed MCAP with one zstd chunk; `mcap.reader.make_reader` reads it.

Message (schema `hlp.Pose`, encoding json):
    {"time": s, "position": {"x": m, "y": m, "z": m},
     "rotation_euler_deg": {"x": deg, "y": deg, "z": deg}}
log_time and publish_time are the VR session time in nanoseconds.
"""

from __future__ import annotations

import dataclasses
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

POSE_SCHEMA_NAME = "hlp.Pose"
_XYZ = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
POSE_JSON_SCHEMA = json.dumps(
    {
        "title": POSE_SCHEMA_NAME,
        "description": "Pose of a tracker or object, Unity frame (x right, y up, z away).",
        "type": "object",
        "properties": {
            "time": {"type": "number", "description": "VR session time [s]"},
            "position": {**_XYZ, "description": "position [m]"},
            "rotation_euler_deg": {**_XYZ, "description": "Unity Euler angles [deg]"},
        },
    }
).encode()

_TEMPLATE = (
    '{"time":',
    ',"position":{"x":',
    ',"y":',
    ',"z":',
    '},"rotation_euler_deg":{"x":',
    ',"y":',
    ',"z":',
    "}}",
)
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


@dataclasses.dataclass(frozen=True)
class Track:
    """One channel: its topic, sample times and one JSON document per sample."""

    topic: str
    log_time_ns: np.ndarray  # uint64, shape (n,)
    payloads: pa.Array  # binary or string, length n


def pose_payloads(columns: list[pa.Array]) -> pa.Array:
    """JSON documents from the 7 text columns time, pos_x..z, rot_x..z (numbers as text)."""
    parts: list[pa.Array | pa.Scalar] = []
    for lit, col in zip(_TEMPLATE, [*columns, None], strict=True):
        parts.append(pa.scalar(lit))
        if col is not None:
            parts.append(col)
    return pc.binary_join_element_wise(*parts, pa.scalar(""))


def seconds_to_ns(seconds: np.ndarray) -> np.ndarray:
    """VR time [s] -> MCAP time [ns] (uint64, rounded)."""
    return np.round(np.asarray(seconds, dtype=np.float64) * 1e9).astype(np.uint64)


def _record(record) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


def _message_records(tracks: list[Track]) -> tuple[pa.Array, np.ndarray, np.ndarray]:
    """All message records in time order, with the channel id and log time of each."""
    arrays, times, channels = [], [], []
    for channel_id, track in enumerate(tracks, start=1):
        n = len(track.payloads)
        payloads = track.payloads.cast(pa.binary())
        lengths = pc.binary_length(payloads).to_numpy(zero_copy_only=False).astype(np.uint64)
        head = np.empty(n, dtype=_MESSAGE_HEADER)
        head["op"] = Opcode.MESSAGE
        head["len"] = lengths + 22
        head["channel"] = channel_id
        head["seq"] = np.arange(n, dtype=np.uint32)
        head["log"] = track.log_time_ns
        head["pub"] = track.log_time_ns
        head_arr = pa.Array.from_buffers(
            pa.binary(_MESSAGE_HEADER.itemsize), n, [None, pa.py_buffer(head.tobytes())]
        ).cast(pa.binary())
        arrays.append(pc.binary_join_element_wise(head_arr, payloads, pa.scalar(b"")))
        times.append(track.log_time_ns)
        channels.append(np.full(n, channel_id, dtype=np.uint16))
    records = pa.concat_arrays(arrays)
    time = np.concatenate(times)
    channel = np.concatenate(channels)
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
        tracks: one channel each, topics unique; schema `hlp.Pose`, JSON encoding.
        metadata: MCAP metadata records, name -> string map.
        compression: "zstd" or "" for the single chunk.
        level: zstd level.
    """
    schema = Schema(id=1, name=POSE_SCHEMA_NAME, encoding="jsonschema", data=POSE_JSON_SCHEMA)
    channels = [
        Channel(
            id=i,
            schema_id=1,
            topic=t.topic,
            message_encoding="json",
            metadata={"frame": "unity", "units": "m, deg, s"},
        )
        for i, t in enumerate(tracks, start=1)
    ]
    records, record_channels, record_times = _message_records(tracks)
    offsets = np.asarray(records.buffers()[1]).view(np.int32)[
        records.offset : records.offset + len(records) + 1
    ]
    data = records.buffers()[2].to_pybytes()[offsets[0] : offsets[-1]]
    prefix = _record(schema) + b"".join(_record(c) for c in channels)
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
    index_offsets = _message_indexes(out, channels, record_channels, record_times, msg_offsets)
    index_length = len(out) - index_start

    metadata_indexes = []
    for name, values in metadata.items():
        rec = _record(Metadata(name=name, metadata=dict(values)))
        metadata_indexes.append(MetadataIndex(offset=len(out), length=len(rec), name=name))
        out += rec
    out += _record(DataEnd(data_section_crc=0))

    stats = Statistics(
        message_count=len(records),
        schema_count=1,
        channel_count=len(channels),
        attachment_count=0,
        metadata_count=len(metadata),
        chunk_count=1,
        message_start_time=t0,
        message_end_time=t1,
        channel_message_counts={
            c.id: len(t.payloads) for c, t in zip(channels, tracks, strict=True)
        },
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
    _summary_and_footer(out, schema, channels, stats, chunk_index, metadata_indexes)
    out += MAGIC
    Path(path).write_bytes(bytes(out))
    return len(records)


def _message_indexes(out: bytearray, channels, record_channels, record_times, msg_offsets):
    """Append one message index record per channel ((log_time, offset-in-chunk) pairs);
    return channel id -> the record's offset."""
    index_offsets: dict[int, int] = {}
    for channel in channels:
        mask = record_channels == channel.id
        pairs = np.empty((int(mask.sum()), 2), dtype="<u8")
        pairs[:, 0] = record_times[mask]
        pairs[:, 1] = msg_offsets[mask]
        body = pairs.tobytes()
        index_offsets[channel.id] = len(out)
        out += bytes([Opcode.MESSAGE_INDEX])
        out += np.array([2 + 4 + len(body)], "<u8").tobytes()
        out += np.array([channel.id], "<u2").tobytes() + np.array([len(body)], "<u4").tobytes()
        out += body
    return index_offsets


def _summary_and_footer(out: bytearray, schema, channels, stats, chunk_index, metadata_indexes):
    """Append the summary section (schema, channels, statistics, chunk and metadata
    indexes), its offsets and the footer, whose CRC covers the summary."""
    summary_start = len(out)
    groups: list[tuple[int, bytes]] = [
        (Opcode.SCHEMA, _record(schema)),
        (Opcode.CHANNEL, b"".join(_record(c) for c in channels)),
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
