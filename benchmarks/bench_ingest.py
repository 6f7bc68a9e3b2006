"""Benchmark: ingest the full archive; print wall time, peak memory and their ratios to targets.

Targets: at most 30 s wall on this 2-core machine, peak memory under 4 GiB.
With --floors, what bounds it, each part on one core on the same archive: unzipping every
member; parsing each CSV on its own with pyarrow; and the work any ingest with these outputs
does (unzip, a participant's files of one header parsed in one call, the movement channels'
JSON documents made in whole-column calls, the frames Parquet encoded, the MCAP chunks
compressed and checksummed), against which the ratio is printed.

    python benchmarks/bench_ingest.py [--source ZIP] [--floors]
"""

from __future__ import annotations

import argparse
import io
import tempfile
import threading
import time
import zipfile
import zlib
from pathlib import Path

import psutil

from pipeline.ingest.participant import FRAMES_PARQUET
from pipeline.ingest.run import run
from pipeline.params import IngestParams

TARGET_S = 30.0
TARGET_BYTES = 4 * 2**30
DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "hlp-vr-dataset-T001-T099.zip"


class PeakRss:
    """Sample the RSS of this process and its children every 50 ms; keep the peak sum."""

    def __init__(self):
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)

    def _poll(self):
        me = psutil.Process()
        while not self._stop.is_set():
            total = me.memory_info().rss
            for child in me.children(recursive=True):
                try:
                    total += child.memory_info().rss
                except psutil.NoSuchProcess:
                    pass
            self.peak = max(self.peak, total)
            time.sleep(0.05)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def floors(source: Path) -> tuple[float, float]:
    """(unzip, per-file parse) on one core [s]: every CSV member read, then each parsed by
    pyarrow on its own (the per-file floor; the ingest parses a participant's files of one
    shape in one call, see `work_floor`)."""
    import pyarrow.csv as pacsv

    with zipfile.ZipFile(source) as zf:
        infos = [i for i in zf.infolist() if i.filename.endswith(".csv")]
        t0 = time.perf_counter()
        raws = [zf.read(i) for i in infos]
        unzip = time.perf_counter() - t0
    t0 = time.perf_counter()
    for raw in raws:
        pacsv.read_csv(io.BytesIO(raw), read_options=pacsv.ReadOptions(use_threads=False))
    return unzip, time.perf_counter() - t0


def documents_floor(source: Path) -> float:
    """The movement channels' JSON documents of every participant made in bulk, on one core
    [s]: its FrameTransforms (`foxglove.MovementDocuments`: the quaternions, the time stamps
    and every document in one pyarrow join) and its arm's line strips, one call for all its
    trials' samples (the ingest makes them a trial at a time). The inputs, its movement
    files parsed as the ingest parses them, are not timed. These documents are 97% of the
    MCAP messages' bytes (sub_03: transforms 61%, arm 36%); the scene and log documents, one
    or a few a trial, are left out."""
    import numpy as np
    import pyarrow as pa

    from pipeline import mcap_io
    from pipeline.dataset import BODIES
    from pipeline.display import COLORS
    from pipeline.ingest import assemble as A
    from pipeline.ingest import foxglove
    from pipeline.ingest import participant as P
    from pipeline.ingest.csvfast import parse_many
    from pipeline.ingest.results import read_participants
    from pipeline.ingest.source import ROOT_MARKER, DatasetSource, open_spec

    src = DatasetSource(open_spec(source))
    info = read_participants(src.read(ROOT_MARKER), ROOT_MARKER)
    seconds = 0.0
    for participant in sorted(info):
        _, pending, _, _ = P._discover(src, participant, info[participant])
        if not pending:  # a participant of another part of the dataset
            continue
        files = [(stem, f) for tf in pending for stem, f in tf.tracks.items()]
        batch = parse_many([f for _, f in files], P.POSE_TEXT, P.POSE_TEXT.names)
        pose = A._PoseArrays(batch)
        keys = [BODIES[stem] for stem, _ in files]
        parts = [x if isinstance(x, tuple) else None for x in batch.parts]
        t0 = time.perf_counter()
        docs = foxglove.MovementDocuments(pose.text, pose.time, pose.pose, parts, keys)
        rows = {}  # joint -> the kept rows of every trial's file of that joint, in trial order
        for joint in foxglove.ARM:
            own = [p for p, k in zip(parts, keys, strict=True) if k == joint]
            starts, counts = np.array(own, dtype=np.int64).reshape(-1, 2).T
            first = np.searchsorted(docs.kept, starts)  # the arm's trackers are never held
            before = np.cumsum(counts) - counts  # a trial's place in the joint's rows
            rows[joint] = np.repeat(first - before, counts) + np.arange(counts.sum())
        hand = pa.array(rows["hand"])
        mcap_io.line_strip_payloads(
            "arm",
            [s.take(hand) for s in docs.stamps],
            [docs.points.take(pa.array(rows[j])) for j in foxglove.ARM],
            foxglove.LINK_THICKNESS_M,
            COLORS["arm"],
        )
        seconds += time.perf_counter() - t0
    src.close()
    return seconds


def work_floor(source: Path, out: Path) -> dict[str, float]:
    """The work any ingest with these outputs does, each part timed on one core [s]:
    unzip every CSV; parse each participant's files of one header in one pyarrow call (the
    bodies joined, every column float where it can be); make the movement channels' JSON
    documents in bulk (`documents_floor`); encode the frames Parquet written
    (`out/frames`, with the ingest's own write options); zstd and CRC the MCAP files' chunks
    (`out/mcap`, the same level, on the uncompressed bodies)."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq
    import zstandard
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    times = {}
    with zipfile.ZipFile(source) as zf:
        infos = [i for i in zf.infolist() if i.filename.endswith(".csv")]
        t0 = time.perf_counter()
        raws = {i.filename: zf.read(i) for i in infos}
        times["unzip"] = time.perf_counter() - t0
    groups: dict[tuple[str, bytes], list[bytes]] = {}
    for name, raw in raws.items():
        header, _, body = raw.partition(b"\n")
        body = body if body.endswith(b"\n") or not body else body + b"\n"
        participant = next((p for p in name.split("/") if p.startswith("sub_")), "")
        groups.setdefault((participant, header.strip()), []).append(body)
    options = pacsv.ReadOptions(use_threads=False, block_size=1 << 26)
    t0 = time.perf_counter()
    for (_, header), bodies in groups.items():
        pacsv.read_csv(io.BytesIO(header + b"\n" + b"".join(bodies)), read_options=options)
    times["parse, batched"] = time.perf_counter() - t0
    times["mcap documents, bulk"] = documents_floor(source)
    tables = [pq.read_table(f) for f in sorted((out / "frames").glob("*.parquet"))]
    t0 = time.perf_counter()
    for table in tables:
        pq.write_table(table, io.BytesIO(), **FRAMES_PARQUET)
    times["frames parquet"] = time.perf_counter() - t0
    level = IngestParams().mcap_zstd_level
    bodies = []
    for f in sorted((out / "mcap").rglob("*.mcap")):
        with open(f, "rb") as stream:
            for record in StreamReader(stream, emit_chunks=True).records:
                if isinstance(record, Chunk):
                    bodies.append(zstandard.ZstdDecompressor().decompress(record.data))
    t0 = time.perf_counter()
    for body in bodies:
        zstandard.ZstdCompressor(level=level).compress(body)
        zlib.crc32(body)
    times["mcap zstd + crc"] = time.perf_counter() - t0
    times["mcap text (bytes)"] = float(sum(len(b) for b in bodies))
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", type=Path, default=DEFAULT)
    ap.add_argument("--floors", action="store_true", help="also measure the two floors")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        with PeakRss() as rss:
            t0 = time.perf_counter()
            report = run(IngestParams(workers=2), args.source, Path(tmp) / "out", quiet=True)
            wall = time.perf_counter() - t0
        work = work_floor(args.source, Path(tmp) / "out") if args.floors else {}
    print(
        f"trials {report['trials_found']} ok {report['trials_ok']} "
        f"frames {report['frames_written']} messages {report['mcap_messages']}"
    )
    print(
        f"ingest wall       {wall:6.1f} s   target {TARGET_S:.0f} s   ratio {wall / TARGET_S:.2f}"
    )
    print(
        f"peak memory (sum) {rss.peak / 2**30:6.2f} GiB target 4 GiB  "
        f"ratio {rss.peak / TARGET_BYTES:.2f}"
    )
    if args.floors:
        unzip, parse = floors(args.source)
        print(f"floor: unzip all  {unzip:6.1f} s   ingest/unzip ratio {wall / unzip:.2f}")
        print(
            f"floor: per-file pyarrow parse, 1 core {parse:6.1f} s   "
            f"ingest/parse ratio {wall / parse:.2f}"
        )
        text = work.pop("mcap text (bytes)")
        for part, seconds in work.items():
            print(f"work floor: {part:18s} {seconds:6.1f} s (1 core)")
        one_core = sum(work.values())
        print(
            f"work floor: all of it {one_core:6.1f} s on 1 core, {one_core / 2:6.1f} s on 2 "
            f"(MCAP text {text / 2**30:.2f} GiB)   ingest/floor ratio {wall / (one_core / 2):.2f}"
        )


if __name__ == "__main__":
    main()
