"""logs/ingest.rrd: recorded trials as they were ingested (table, walls, start, moving
obstacles, target, arm joints and links over time)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import pyarrow.compute as pc
import pyarrow.parquet as pq
import rerun.blueprint as rrb

from pipeline import ingested, rerun_io
from pipeline.dataset import TRIAL_DIR_RE, TRIAL_KEYS


def save_recording(out_dir: Path, selection: tuple[str, ...], rrd_path) -> list[str]:
    """Write logs/ingest.rrd for the selected ok trials; return the ones logged."""
    out_dir = Path(out_dir)
    trials = pq.read_table(out_dir / "trials.parquet")
    objects = pq.read_table(out_dir / "objects.parquet")
    ok = {
        f"{p}/T{t:03d}"
        for p, t, s in zip(
            *(trials.column(c).to_pylist() for c in ("participant", "trial", "status")), strict=True
        )
        if s == "ok"
    }
    chosen = [ref for ref in selection if ref in ok]
    if not chosen and ok:
        chosen = sorted(ok)[:1]
    views = []
    for ref in chosen:
        participant, t = ref.split("/")
        trial = int(TRIAL_DIR_RE.match(t).group(1))
        views.append(_trial_tracks(out_dir, trials, objects, participant, trial))
    save_trials(rrd_path, views)
    return chosen


def _trial_tracks(out_dir, trials, objects, participant, trial) -> rerun_io.TrialTracks:
    frames = ingested.trial_frames(out_dir, participant, trial)
    sel = pc.and_(pc.equal(objects["participant"], participant), pc.equal(objects["trial"], trial))
    layout = objects.filter(sel).to_pylist()
    row = trials.filter(
        pc.and_(pc.equal(trials["participant"], participant), pc.equal(trials["trial"], trial))
    ).to_pylist()[0]
    bodies, yaw = ingested.body_tracks(frames)
    shown = {**row, "duration": f"{row['duration']:.2f} s"}
    keys = (*TRIAL_KEYS, "duration")
    info = "\n".join(f"- **{k}**: {'-' if shown[k] is None else shown[k]}" for k in keys)
    return rerun_io.TrialTracks(
        name=f"{participant}_T{trial:03d}",
        time=frames.column("time").to_numpy(),
        bodies=bodies,
        yaw_deg=yaw,
        layout=layout,
        info=info,
    )


def _blueprint(trials: Iterable[rerun_io.TrialTracks]) -> rrb.Blueprint:
    views = [
        rrb.Horizontal(
            rerun_io.scene_view(t),
            rrb.TextDocumentView(origin=f"trials/{t.name}/info", name="info"),
            column_shares=[4, 1],
            name=t.name,
        )
        for t in trials
    ]
    return rerun_io.blueprint(views, "trial_time")


def save_trials(path: str | Path, trials: list[rerun_io.TrialTracks]) -> None:
    """Write one .rrd recording holding every trial, atomically."""

    def log(rec):
        for trial in trials:
            rerun_io.log_trial(rec, trial)

    rerun_io.save_recording(path, _blueprint(trials), log)
