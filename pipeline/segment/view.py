"""Rerun views of segmented demos: `hlp view` and logs/segment.rrd.

A demo is segmented again here with the core (deterministic, a few ms), so the view shows
exactly what the segment stage computes. In a mode that mirrors left-handed participants the
whole demo is shown mirrored (x negated), as the learners see it.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import rerun as rr
import rerun.blueprint as rrb

from pipeline import ingested, rerun_io
from pipeline.core import arm
from pipeline.core import examples as ex
from pipeline.core import layout_segmentation as ls
from pipeline.core import taskspace as ts
from pipeline.core.modes import quirks
from pipeline.core.segmentation import Rejected, segment_trial
from pipeline.dataset import BLOCK_NAMES, OBSTACLE_HEIGHT, TRIAL_DIR_RE, display_name
from pipeline.demos import demo_trials, participant_demos, participant_layout_demos
from pipeline.errors import HlpError


def parse_trial(text: str) -> int:
    """'25', 'T025' -> 25."""
    m = TRIAL_DIR_RE.match(text) if text.upper().startswith("T") else None
    try:
        return int(m.group(1)) if m else int(text)
    except ValueError:
        raise HlpError(f"trial {text!r} is not a number like 25 or T025") from None


def _demo_row(ingest_dir: Path, participant: str, trial: int, blocks: tuple[str, ...]) -> dict:
    demos = demo_trials(ingest_dir, blocks)
    rows = demos.filter(pc.equal(demos["participant"], participant)).to_pylist()
    if not rows:
        found = sorted(set(demos.column("participant").to_pylist()))
        raise HlpError(f"participant {participant!r} has no demos; found: {', '.join(found)}")
    row = next((r for r in rows if r["trial"] == trial), None)
    if row is None:
        valid = " ".join(str(r["trial"]) for r in rows)
        raise HlpError(
            f"{participant} trial {trial} is not a success of the {'/'.join(blocks)} block;"
            f" demos: {valid}"
        )
    return row


def demo_view(ingest_dir: Path, participant: str, trial: int, mode: str):
    """(TrialTracks, DemoOverlay) of one demo; HlpError naming the valid choices."""
    ingest_dir = Path(ingest_dir)
    q = quirks(mode)
    if q.general_layout:
        return _layout_demo_view(ingest_dir, participant, trial, mode)
    row = _demo_row(ingest_dir, participant, trial, ("structured",))
    mirror = q.mirror_left_handed and row["handedness"] == "left"
    (demo,) = participant_demos(ingest_dir, participant, [row], mirror)
    try:
        if demo.rejected is not None:
            raise demo.rejected
        seg = segment_trial(demo.inp, q)
        ex.path_examples(seg, demo.inp.scene, q)
        directions = ex.direction_examples(seg, demo.inp.scene, demo.final_positions, q)
    except Rejected as exc:
        raise HlpError(f"{participant} T{trial:03d} is rejected in {mode} mode: {exc}") from None
    tracks = _tracks(ingest_dir, participant, trial, mirror, row, mode)
    return tracks, _overlay(demo, seg, {d.obj: d.label for d in directions}, tracks)


def _tracks(ingest_dir, participant, trial, mirror, row, mode) -> rerun_io.TrialTracks:
    frames = ingested.trial_frames(ingest_dir, participant, trial)
    objects = ingested.objects(ingest_dir, participant)
    objects = objects.filter(pc.equal(objects["trial"], trial))
    sign = -1.0 if mirror else 1.0
    layout = []
    for r in objects.to_pylist():
        layout.append({**r, "x": 0.0 + sign * r["x"]})
    bodies, yaw = ingested.body_tracks(frames, mirror)
    l0 = np.linalg.norm((bodies["shoulder"] - bodies["elbow"])[0, [0, 2]])
    bodies["neck"] = bodies["shoulder"] - np.array([l0, 0.0, 0.0])
    info = (
        f"- **mode**: {mode}{' (mirrored: left-handed)' if mirror else ''}\n"
        f"- **participant**: {participant}, handedness {row['handedness']}\n"
        f"- **trial**: {trial}, {row['n_samples']} samples"
    )
    return rerun_io.TrialTracks(
        name=f"{participant}_T{trial:03d}",
        time=frames.column("time").to_numpy(),
        bodies=bodies,
        yaw_deg=yaw,
        layout=layout,
        info=info,
        arm_joints=("neck", "shoulder", "elbow", "hand"),
    )


def _overlay(demo, seg, labels: dict[str, str], tracks) -> DemoOverlay:
    scene = demo.inp.scene
    table_y = next((r["y"] for r in tracks.layout if r["object"] == "TableTop"), 0.73)
    box_y = table_y + OBSTACLE_HEIGHT / 2
    gaps = np.array(
        [
            [b[0] + b[2] / 2, box_y, b[1] + b[3] / 2, b[2], OBSTACLE_HEIGHT, b[3]]
            for b in scene.gaps_bl
        ]
    )
    hand = tracks.bodies["hand"]
    lines = [f"**interaction** {list(seg.interaction)} (1: moved an object)", ""]
    for r in (1, 2):
        if seg.interaction[r - 1]:
            name = next(m for m in seg.moved if (scene.names.index(m) < 3) == (r == 1))
            lines.append(
                f"- **row {r}**: moved {display_name(name)}"
                f" to {labels[name]} (motion in samples {seg.periods[name]})"
            )
        else:
            lines.append(f"- **row {r}**: through gap {seg.selected_gaps[r - 1]}")
    lines.append(f"- **goal sample**: {seg.goal}; L = {seg.lengths.total:.3f} m")
    config = arm.configuration(
        demo.inp.hand,
        demo.inp.elbow,
        demo.inp.shoulder,
        arm.neck(demo.inp.shoulder, demo.inp.elbow),
    )
    chosen = tuple(g for g in seg.selected_gaps if g)
    rows = tuple(
        (f"row {k + 1}", table_y + 0.001, (ts.TABLE_LEFT, float(z)), (ts.TABLE_RIGHT, float(z)))
        for k, z in enumerate(scene.row_y)
    )
    return DemoOverlay(gaps, chosen, rows, _keypoints(seg, hand), "\n".join(lines), config)


def _keypoints(seg, hand: np.ndarray) -> tuple[tuple[str, np.ndarray, int], ...]:
    names = {
        "start": "start",
        "gap": "",
        "approach": "approach ",
        "end_of_move": "end ",
        "target": "target",
    }
    keypoints = []
    for k in seg.keypoints:
        element = display_name(k.element)
        label = names[k.kind] + (element if k.kind in ("gap", "approach", "end_of_move") else "")
        keypoints.append(
            (f"{label} ({k.direction})" if k.kind != "start" else label, hand[k.sample], k.sample)
        )
    return tuple(keypoints)


def _layout_demo_view(ingest_dir: Path, participant: str, trial: int, mode: str):
    """A demo of any block in the generalised model: its found rows (lines across the table
    along the reach), gaps, keypoints and every moved obstacle."""
    row = _demo_row(ingest_dir, participant, trial, BLOCK_NAMES)
    mirror = quirks(mode).mirror_left_handed and row["handedness"] == "left"
    (demo,) = participant_layout_demos(ingest_dir, participant, [row], mirror)
    try:
        if demo.rejected is not None:
            raise demo.rejected
        seg = ls.segment(demo.inp)
        directions = ls.direction_examples(seg, demo.inp.scene, demo.final_positions)
    except Rejected as exc:
        raise HlpError(f"{participant} T{trial:03d} is rejected in {mode} mode: {exc}") from None
    tracks = _tracks(ingest_dir, participant, trial, mirror, row, mode)
    scene = demo.inp.scene
    table_y = next((r["y"] for r in tracks.layout if r["object"] == "TableTop"), 0.73)
    box_y = table_y + OBSTACLE_HEIGHT / 2
    gaps = np.array(
        [[c[0], box_y, c[1], c[2], OBSTACLE_HEIGHT, c[3]] for c in scene.gaps_c]
    ).reshape(-1, 6)
    chosen = tuple(
        int(e) + 1 for d, e in zip(seg.decisions, seg.elements, strict=True) if d == "gap"
    )
    rows = []
    for r, depth in enumerate(scene.row_v):
        gap_u = scene.gap_u[scene.gap_row == r]
        lo, hi = (gap_u.min(), gap_u.max()) if len(gap_u) else (-0.1, 0.1)
        a, b = (scene.reach.to_world(np.array([u, depth])) for u in (lo, hi))
        rows.append((f"row {r + 1}", table_y + 0.001, tuple(a), tuple(b)))
    labels = {d.obj: d.label for d in directions}
    lines = [
        f"**block** {row['block']}: {scene.rows} rows found from {len(scene.names)} obstacles; "
        f"moved {', '.join(display_name(scene.names[k]) for k in seg.moved) or 'nothing'}",
        "",
    ]
    for r, (d, e) in enumerate(zip(seg.decisions, seg.elements, strict=True)):
        members = ", ".join(display_name(scene.names[i]) for i in scene.row_elements(r)[1])
        if d == "object":
            name = scene.names[e]
            lines.append(
                f"- **row {r + 1}** ({members}): moved {display_name(name)} to "
                f"{labels.get(name, '?')} (motion in samples {seg.periods[name]})"
            )
        else:
            over = " (over an obstacle's edge)" if r in seg.through_obstacle else ""
            lines.append(f"- **row {r + 1}** ({members}): through gap {e + 1}{over}")
    lines.append(f"- **goal sample**: {seg.goal}; L = {seg.lengths.total:.3f} m")
    config = arm.configuration(
        demo.inp.hand,
        demo.inp.elbow,
        demo.inp.shoulder,
        arm.neck(demo.inp.shoulder, demo.inp.elbow),
    )
    yaw = float(np.arctan2(scene.reach.u[1], scene.reach.u[0]))
    overlay = DemoOverlay(
        gaps,
        chosen,
        tuple(rows),
        _keypoints(seg, tracks.bodies["hand"]),
        "\n".join(lines),
        config,
        gap_yaw=yaw,
    )
    return tracks, overlay


def demo_refs(selection, ingest_dir: Path, mode: str = "reference") -> list[tuple[str, int]]:
    """Parse 'sub_01/T025' references, keeping those that are demos of this ingest output
    (the structured block; every block in a general-layout mode)."""
    demos = demo_trials(ingest_dir, BLOCK_NAMES if quirks(mode).general_layout else ("structured",))
    have = set(
        zip(demos.column("participant").to_pylist(), demos.column("trial").to_pylist(), strict=True)
    )
    refs = []
    for ref in selection:
        participant, t = ref.split("/")
        key = (participant, parse_trial(t))
        if key in have:
            refs.append(key)
    return refs


def save_segment_recording(ingest_dir: Path, selection, mode: str, path) -> list[str]:
    """Write the demos of `selection` that exist and segment in `mode` to one .rrd."""
    views = []
    for participant, trial in demo_refs(selection, ingest_dir, mode):
        try:
            views.append(demo_view(ingest_dir, participant, trial, mode))
        except HlpError:
            continue
    save_demos(path, views)
    return [t.name for t, _ in views]


# ---- drawing ------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class DemoOverlay:
    """The segmentation drawn over a trial.

    Attributes:
        gaps: (m, 6) gap boxes as Unity (x, y, z) centre and (width, height, depth) [m].
        chosen_gaps: gap ids (1-m) the human went through.
        rows: ((label, y, (x0, z0), (x1, z1)), ...) row lines across the table at height y [m].
        keypoints: ((label, Unity xyz [m], sample), ...).
        decisions: markdown text, the decision per row.
        angles: (n, 2) shoulder and elbow angle per sample [rad].
    """

    gaps: np.ndarray
    chosen_gaps: tuple[int, ...]
    rows: tuple[tuple[str, float, float], ...]
    keypoints: tuple[tuple[str, np.ndarray, int], ...]
    decisions: str
    angles: np.ndarray
    gap_yaw: float = 0.0  # rad: the gaps' width direction from Unity x towards z


def _log_overlay(
    rec: rr.RecordingStream, trial: rerun_io.TrialTracks, overlay: DemoOverlay
) -> None:
    root = f"trials/{trial.name}"
    for k, box in enumerate(overlay.gaps, start=1):
        chosen = k in overlay.chosen_gaps
        rec.log(
            f"{root}/gaps/gap_{k}",
            rr.Boxes3D(
                centers=[rerun_io.to_display(box[:3])],
                sizes=[rerun_io.extent_to_display(*box[3:])],
                rotation_axis_angles=[
                    rr.RotationAxisAngle(axis=(0, 0, 1), radians=overlay.gap_yaw)
                ],
                colors=[rerun_io.COLORS["gap_chosen"] if chosen else rerun_io.COLORS["gap"]],
                fill_mode="solid",
                labels=[f"gap {k}" + (", chosen" if chosen else "")],
            ),
            static=True,
        )
    for label, y, (x0, z0), (x1, z1) in overlay.rows:
        rec.log(
            f"{root}/rows/{label.replace(' ', '_')}",
            rr.LineStrips3D(
                [rerun_io.to_display([[x0, y, z0], [x1, y, z1]])],
                colors=[rerun_io.COLORS["row"]],
                labels=[label],
            ),
            static=True,
        )
    # Keypoints numbered in the scene (long names at the far row pile up), named in the text.
    rec.log(
        f"{root}/keypoints",
        rr.Points3D(
            rerun_io.to_display(np.array([p for _, p, _ in overlay.keypoints])),
            labels=[str(k) for k in range(1, len(overlay.keypoints) + 1)],
            colors=[rerun_io.COLORS["keypoint"]] * len(overlay.keypoints),
            radii=[0.01] * len(overlay.keypoints),
        ),
        static=True,
    )
    legend = "\n".join(
        f"{k}. {label} (sample {sample})"
        for k, (label, _, sample) in enumerate(overlay.keypoints, start=1)
    )
    rec.log(
        f"{root}/decisions",
        rr.TextDocument(
            f"{overlay.decisions}\n\n**Keypoints** (magenta, numbered in the scene)\n\n{legend}",
            media_type="text/markdown",
        ),
        static=True,
    )
    indexes = rerun_io.trial_indexes(trial.time)
    for j, name in enumerate(("theta_sh", "theta_el")):
        rec.send_columns(
            f"{root}/angles/{name}",
            indexes=indexes,
            columns=rr.Scalars.columns(scalars=overlay.angles[:, j]),
        )


def save_demos(path: str | Path, demos: list[tuple[rerun_io.TrialTracks, DemoOverlay]]) -> None:
    """Write one .rrd of segmented demos (scene, arm, gaps, keypoints, decisions, angles)."""
    rerun_io.save_recording(
        path, _demo_blueprint([t for t, _ in demos]), lambda rec: _log_demos(rec, demos)
    )


def show_demos(demos: list[tuple[rerun_io.TrialTracks, DemoOverlay]]) -> None:
    """Open the rerun viewer on segmented demos (needs a display)."""
    rec = rr.RecordingStream(rerun_io.APP_ID, recording_id="hlp-view")
    rec.spawn(default_blueprint=_demo_blueprint([t for t, _ in demos]))
    _log_demos(rec, demos)
    rec.flush()


def _log_demos(rec, demos) -> None:
    for trial, overlay in demos:
        rerun_io.log_trial(rec, trial)
        _log_overlay(rec, trial, overlay)


def _demo_blueprint(trials: Iterable[rerun_io.TrialTracks]) -> rrb.Blueprint:
    views = [
        rrb.Horizontal(
            rerun_io.scene_view(t),
            rrb.Vertical(
                rrb.TextDocumentView(origin=f"trials/{t.name}/decisions", name="decisions"),
                rrb.TimeSeriesView(origin=f"trials/{t.name}/angles", name="arm angles [rad]"),
                row_shares=[1, 1],
            ),
            column_shares=[3, 2],
            name=t.name,
        )
        for t in trials
    ]
    return rerun_io.blueprint(views, "trial_time")


def main(args) -> int:
    """`hlp` view: its options are declared in `pipeline/stages.py`."""
    view = demo_view(args.inp, args.participant, parse_trial(args.trial), args.mode)
    if args.save:
        save_demos(args.save, [view])
        print(f"view: saved {args.save}", file=sys.stderr)
    else:
        show_demos([view])
    return 0
