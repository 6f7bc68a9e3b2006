"""Benchmark: ingest the full archive; print wall time, peak memory and their ratios to targets.

Targets: at most 30 s wall on this 2-core machine, peak memory under 4 GiB.
Floors for scale: unzipping every member, and parsing each CSV separately with pyarrow on
one core (both measured here, on the same archive).

    python benchmarks/bench_ingest.py [--source ZIP] [--floors]
"""

from __future__ import annotations

import argparse
import io
import tempfile
import threading
import time
import zipfile
from pathlib import Path

import psutil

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", type=Path, default=DEFAULT)
    ap.add_argument("--floors", action="store_true", help="also measure the two floors")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp, PeakRss() as rss:
        t0 = time.perf_counter()
        report = run(IngestParams(workers=2), args.source, Path(tmp) / "out", quiet=True)
        wall = time.perf_counter() - t0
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


if __name__ == "__main__":
    main()
