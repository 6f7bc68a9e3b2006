"""The ingest stage: the raw dataset (zip or folder) into validated tables, MCAP and rerun.

Outputs under `out`:
    trials.parquet        one row per trial found, ok or quarantined (with reason)
    frames/<p>.parquet    per-sample tracks of every ok trial, one file per participant
    objects.parquet       grid and scene layout rows of every ok trial
    interactions.parquet  interaction log rows of every ok trial
    mcap/<p>/TNNN.mcap    MCAP copy of every ok trial
    report.json           counts (DVC metric)
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from pipeline import parallel, schemas
from pipeline.atomic import atomic_dir, claims
from pipeline.dataset import PARTICIPANT_RE
from pipeline.errors import SourceError
from pipeline.ingest.faults import CODES
from pipeline.ingest.participant import ParticipantResult, ingest_participant
from pipeline.ingest.results import read_participants
from pipeline.ingest.source import ROOT_MARKER, DatasetSource, open_spec
from pipeline.paramfile import overrides, read
from pipeline.params import DataParams, IngestParams
from pipeline.provenance import stamped


@claims("ingest", out="out_dir", inputs=("source_path",))
def run(
    params: IngestParams,
    source_path: str | os.PathLike,
    out_dir: str | os.PathLike,
    rrd_path: str | os.PathLike | None = None,
    quiet: bool = False,
) -> dict:
    """Ingest the dataset at `source_path` (a zip or folder, or a list of them: the parts
    of one dataset) into `out_dir`; return the report."""
    spec = open_spec(source_path)
    source = DatasetSource(spec)
    try:
        participants = read_participants(source.read(ROOT_MARKER), ROOT_MARKER)
        folders = sorted({m.split("/", 1)[0] for m in source.members if "/" in m})
        ignored_top = sorted(
            m
            for m in source.members
            if ("/" not in m and m not in (ROOT_MARKER, "README.md"))
            or ("/" in m and not PARTICIPANT_RE.match(m.split("/", 1)[0]))
        )
        todo = [p for p in folders if PARTICIPANT_RE.match(p)]
        sizes = defaultdict(int)
        for member, size in source.members.items():
            sizes[member.split("/", 1)[0]] += size
    finally:
        source.close()
    if not todo:
        raise SourceError(f"source '{spec.path}' holds no participant folders (sub_XX/)")

    out_dir = Path(out_dir)
    with atomic_dir(out_dir, "ingest") as tmp:
        results = _run_workers(params, spec, todo, participants, sizes, tmp, quiet)
        trials = _trials_table(results)
        pq.write_table(trials, tmp / "trials.parquet")
        pq.write_table(pa.concat_tables([r.objects for r in results]), tmp / "objects.parquet")
        pq.write_table(
            pa.concat_tables([r.interactions for r in results]), tmp / "interactions.parquet"
        )
        report = _report(spec, trials, results, participants, ignored_top)
        (tmp / "report.json").write_text(json.dumps(stamped(report), indent=2) + "\n")
        keys = ("trials_found", "trials_ok", "trials_quarantined", "frames_written")
        headline = {k: report[k] for k in (*keys, "structured_success_ok")}
        (tmp / "metrics.json").write_text(json.dumps(headline, indent=1) + "\n")
    if rrd_path is not None:
        from pipeline.ingest.view import save_recording

        save_recording(out_dir, params.rerun_trials, rrd_path)
    return report


def _run_workers(params, spec, todo, participants, sizes, tmp, quiet) -> list[ParticipantResult]:
    order = sorted(todo, key=lambda p: -sizes[p])  # largest first balances the two workers
    args = [
        (spec, p, participants.get(p), str(tmp), params.mcap_compression, params.mcap_zstd_level)
        for p in order
    ]
    done = parallel.run_tasks(
        ingest_participant,
        args,
        workers=params.workers,
        desc="ingest",
        unit="participant",
        quiet=quiet,
    )
    return sorted((r for _, r in done), key=lambda r: r.participant)


def _trials_table(results: list[ParticipantResult]) -> pa.Table:
    rows = [row for r in results for row in r.trials]
    table = pa.Table.from_pylist(rows, schema=schemas.TRIALS)
    table = table.sort_by([("participant", "ascending"), ("trial", "ascending")])
    return schemas.conform(table, schemas.TRIALS, "trials")


def _report(spec, trials: pa.Table, results, participants, ignored_top) -> dict:
    df = trials.select(
        [
            "participant",
            "trial",
            "block",
            "outcome",
            "status",
            "reason_code",
            "reason",
            "n_samples",
            "n_repeated",
            "n_short_object_files",
        ]
    ).to_pylist()
    by_participant: dict = defaultdict(lambda: defaultdict(Counter))
    by_block: dict = defaultdict(Counter)
    outcomes: dict = defaultdict(Counter)
    for row in df:
        block = row["block"] or "unknown"
        by_participant[row["participant"]][block][row["status"]] += 1
        by_block[block][row["status"]] += 1
        outcomes[block][row["outcome"] or "unknown"] += 1
    ok = [r for r in df if r["status"] == "ok"]
    quarantined = [r for r in df if r["status"] != "ok"]
    structured_success_ok = sum(
        1 for r in ok if r["block"] == "structured" and r["outcome"] == "Success"
    )
    samples_kept = sum(r["n_samples"] for r in ok)
    return {
        "source": " + ".join(Path(p.path).name for p in spec.parts or (spec,)),
        "sources": [Path(p.path).name for p in spec.parts or (spec,)],  # every part read
        "trials_found": len(df),
        "trials_ok": len(ok),
        "trials_quarantined": len(quarantined),
        "structured_success_ok": structured_success_ok,
        "participants": len(results),
        "participants_listed_without_data": sorted(
            set(participants) - {r.participant for r in results}
        ),
        "by_block": {b: dict(c) for b, c in sorted(by_block.items())},
        "outcomes_by_block": {b: dict(sorted(c.items())) for b, c in sorted(outcomes.items())},
        "by_participant": {
            p: {b: dict(c) for b, c in sorted(blocks.items())}
            for p, blocks in sorted(by_participant.items())
        },
        "quarantined_by_reason": {
            code: sum(1 for r in quarantined if r["reason_code"] == code)
            for code in CODES
            if any(r["reason_code"] == code for r in quarantined)
        },
        "quarantined": {f"{r['participant']}/T{r['trial']:03d}": r["reason"] for r in quarantined},
        "samples_read": sum(r.samples_read for r in results),
        "frames_written": samples_kept,
        "repeated_tracker_samples": sum(r["n_repeated"] for r in ok),
        "object_files_one_row_short": sum(r["n_short_object_files"] for r in ok),
        "mcap_files": len(ok),
        "mcap_messages": sum(r.messages_written for r in results),
        "mcap_transforms": sum(r.transforms_written for r in results),
        "mcap_samples_held": sum(r.samples_held for r in results),
        "ignored_files": sorted([*ignored_top, *(f for r in results for f in r.ignored_files)]),
        "source_problems": [p for r in results for p in r.problems],
    }


def main(args) -> int:
    """`hlp` ingest: its options are declared in `pipeline/stages.py`."""
    params = read(IngestParams, args.params, overrides(args, "workers"))
    sources = args.source or read(DataParams, args.params).sources
    t0 = time.perf_counter()
    report = run(params, sources, args.out, rrd_path=args.rrd, quiet=args.quiet)
    elapsed = time.perf_counter() - t0
    print(
        f"ingest: {report['trials_found']} trials found, {report['trials_ok']} ok, "
        f"{report['trials_quarantined']} quarantined "
        f"{json.dumps(report['quarantined_by_reason'])}; "
        f"{report['structured_success_ok']} structured successes; "
        f"{report['frames_written']} frames; {elapsed:.1f} s",
        file=sys.stderr,
    )
    return 0
