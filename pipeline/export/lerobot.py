"""The ingested trials as a LeRobot v3.0 dataset (Parquet episodes, no video).

One episode per ok trial, at the VR's 90 fps, episodes in (participant, trial) order, one data
file per participant. Per frame, each pose is x, y, z [m] and a unit quaternion qx, qy, qz, qw
in the display frame of `pipeline.display` (right-handed, z up: Unity (x, z, y), the frame of
the MCAP copies and the recordings); a body's quaternions keep one sign along an episode:
    observation.state              float32 (28,) the arm's trackers: hand, wrist, elbow,
                                   shoulder
    observation.environment_state  float32 (49,) the target and the six obstacles; 0 where the
                                   object is absent
    observation.objects_present    bool (7,) which of those objects has a sample this frame
    action                         float32 (7,) the next frame's hand pose (the last frame:
                                   its own)
    interaction                    bool (4,) an interaction-log event of each type
                                   (PickedUp, Pushed, LeftGate, RightGate) is under way
    vr_time_us                     int64 (1,) VR session time [us]: the recording's clock (four
                                   decimals of a second) exactly, through any conversion
    trial_time                     float32 (1,) seconds since the trial's first sample (float32
                                   rounds it by under 4 us in a trial shorter than 64 s);
                                   `timestamp` is frame_index / 90 as the format requires
Per episode (meta/episodes): participant, trial, block, trial_type, outcome, `success` (the
outcome is Success, so failed trials are filtered in one line), handedness, shared_trial and,
given the train stage's splits, `fold_<k>` = 'train' | 'test' for each cross-participant fold,
so a split can be made from the dataset alone. Tasks: the block and the outcome. The layout,
info.json and stats follow LeRobot's v3.0 code (`lerobot` 0.4.4):
meta/info.json, meta/stats.json, meta/tasks.parquet, meta/episodes/chunk-000/file-000.parquet,
data/chunk-000/file-NNN.parquet.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from pipeline import ingested
from pipeline.atomic import atomic_dir, claims
from pipeline.dataset import OBJECTS, POSE_FIELDS, SAMPLE_RATE_HZ, TRACKERS
from pipeline.display import display_quaternions, to_display
from pipeline.errors import InputError
from pipeline.parallel import run_tasks

CODEBASE_VERSION = "v3.0"
FPS = int(SAMPLE_RATE_HZ)
ROBOT_TYPE = "human_arm_vr"
ARM = tuple(TRACKERS.values())  # hand, wrist, elbow, shoulder
ENVIRONMENT = tuple(OBJECTS.values())  # target, then the six obstacles
INTERACTIONS = ("PickedUp", "Pushed", "LeftGate", "RightGate")
QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_FILE = "meta/episodes/chunk-000/file-000.parquet"
EPISODE_KEYS = ("participant", "trial", "block", "trial_type", "outcome", "handedness")


POSE = ("x", "y", "z", "qx", "qy", "qz", "qw")  # position [m] and unit quaternion, display frame


def _names(bodies) -> list[str]:
    return [f"{b}.{f}" for b in bodies for f in POSE]


FEATURES: dict[str, dict] = {
    "observation.state": {"dtype": "float32", "shape": [28], "names": _names(ARM)},
    "observation.environment_state": {
        "dtype": "float32",
        "shape": [49],
        "names": _names(ENVIRONMENT),
    },
    "observation.objects_present": {"dtype": "bool", "shape": [7], "names": list(ENVIRONMENT)},
    "action": {"dtype": "float32", "shape": [7], "names": [f"next_hand.{f}" for f in POSE]},
    "interaction": {"dtype": "bool", "shape": [4], "names": list(INTERACTIONS)},
    "vr_time_us": {"dtype": "int64", "shape": [1], "names": None},
    "trial_time": {"dtype": "float32", "shape": [1], "names": None},
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}


@dataclasses.dataclass(frozen=True)
class ExportSummary:
    episodes: int
    frames: int
    tasks: int
    files: int


def task_text(block: str, outcome: str) -> str:
    """The task of an episode: reaching through the clutter, its block and its outcome."""
    return f"reach for the target through the clutter (block {block}, outcome {outcome})"


def _columns(table: pa.Table, bodies) -> np.ndarray:
    """(n, len(bodies), 6) float64 of the bodies' Unity pose columns (NaN where absent)."""
    cols = [
        table.column(f"{b}_{f}").to_numpy(zero_copy_only=False).astype(np.float64)
        for b in bodies
        for f in POSE_FIELDS
    ]
    return np.column_stack(cols).reshape(table.num_rows, len(bodies), 6)


def poses(unity: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Display-frame poses (n, bodies, 7): position (x, y, z) [m] and unit quaternion
    (qx, qy, qz, qw), from Unity poses (n, bodies, 6); each body's quaternions keep one
    hemisphere along an episode (no sign jumps), the first of an episode with w >= 0.
    NaN stays NaN. `starts`: the episodes' first rows."""
    n, k, _ = unity.shape
    out = np.empty((n, k, 7))
    out[..., :3] = to_display(unity[..., :3])
    q = display_quaternions(unity[..., 3:].reshape(-1, 3)).reshape(n, k, 4)
    flip = np.ones((n, k))
    if n > 1:
        dot = np.einsum("ijk,ijk->ij", q[1:], q[:-1])
        flip[1:] = np.where(dot < 0, -1.0, 1.0)
    flip[starts] = 1.0
    flip = np.cumprod(flip, axis=0)
    flip /= flip[np.repeat(starts, np.diff(np.append(starts, n)))]  # restart each episode
    out[..., 3:] = q * flip[..., None]
    return out


def _interaction_flags(time: np.ndarray, starts: np.ndarray, events: pa.Table, n: int):
    """(n, 4) bool: per frame, whether an event of each type is under way, [start, end);
    an open end runs to the episode's end. `starts` are the episodes' first rows; time is
    sorted within each episode."""
    flags = np.zeros((n, len(INTERACTIONS)), dtype=bool)
    if events.num_rows == 0:
        return flags
    bounds = np.append(starts, n)
    ep = events.column("episode").to_numpy()
    key = np.repeat(np.arange(len(starts)), np.diff(bounds)) * 1e5 + time
    t0 = events.column("start_time").to_numpy()
    t1 = events.column("end_time").to_numpy(zero_copy_only=False).astype(np.float64)
    first = np.searchsorted(key, ep * 1e5 + t0, side="left")
    last = np.where(np.isnan(t1), bounds[ep + 1], np.searchsorted(key, ep * 1e5 + t1, "left"))
    last = np.minimum(last, bounds[ep + 1])
    kind = np.array([INTERACTIONS.index(k) for k in events.column("interaction_type").to_pylist()])
    for j in range(len(INTERACTIONS)):
        delta = np.zeros(n + 1, dtype=np.int64)
        sel = (kind == j) & (last > first)
        np.add.at(delta, first[sel], 1)
        np.add.at(delta, last[sel], -1)
        flags[:, j] = np.cumsum(delta[:-1]) > 0
    return flags


def _fixed(values: np.ndarray, dtype) -> pa.Array:
    width = values.shape[1]
    flat = pa.array(np.ascontiguousarray(values, dtype=dtype).reshape(-1))
    return pa.FixedSizeListArray.from_arrays(flat, width)


def _stats(values: np.ndarray) -> dict[str, list]:
    """LeRobot's per-feature statistics of (n, d) values: min, max, mean, std, count, q01-q99."""
    v = values.astype(np.float64)
    out = {
        "min": v.min(axis=0),
        "max": v.max(axis=0),
        "mean": v.mean(axis=0),
        "std": v.std(axis=0),
        "count": np.array([len(v)]),
    }
    qs = np.quantile(v, list(QUANTILES.values()), axis=0)
    out.update({k: qs[i] for i, k in enumerate(QUANTILES)})
    return {k: a.tolist() for k, a in out.items()}


def _participant_frames(
    ingest_dir: Path, participant: str, episodes: pd.DataFrame, events: pa.Table, first: int
):
    """The data table of one participant's episodes (global indices from `first`) and, per
    feature, its (n, d) values for the statistics."""
    frames = ingested.frames(ingest_dir, participant, episodes["trial"].tolist())
    trial = frames.column("trial").to_numpy()
    change = np.flatnonzero(np.diff(trial)) + 1
    starts = np.concatenate([[0], change])
    lengths = np.diff(np.append(starts, len(trial)))
    n = len(trial)
    time = frames.column("time").to_numpy()
    state = poses(_columns(frames, ARM), starts).reshape(n, -1)
    env = poses(_columns(frames, ENVIRONMENT), starts)
    present = ~np.isnan(env).any(axis=2)
    env = np.nan_to_num(env.reshape(n, -1), nan=0.0)
    hand = state[:, :7]
    action = np.empty_like(hand)
    action[:-1] = hand[1:]
    ends = np.append(starts[1:], n) - 1
    action[ends] = hand[ends]
    ep_local = np.repeat(np.arange(len(starts)), lengths)
    trial_to_ep = dict(zip(episodes["trial"], range(len(episodes)), strict=True))
    events = events.filter(pc.is_in(events["trial"], pa.array(list(trial_to_ep), pa.int16())))
    ev = events.append_column(
        "episode",
        pa.array([trial_to_ep[t] for t in events.column("trial").to_pylist()], pa.int64()),
    )
    flags = _interaction_flags(time, starts, ev, n)
    frame_index = np.arange(n) - np.repeat(starts, lengths)
    values = {
        "observation.state": state.astype(np.float32),
        "observation.environment_state": env.astype(np.float32),
        "observation.objects_present": present,
        "action": action.astype(np.float32),
        "interaction": flags,
        "vr_time_us": np.round(time * 1e6).astype(np.int64)[:, None],
        "trial_time": (time - np.repeat(time[starts], lengths)).astype(np.float32)[:, None],
        "timestamp": (frame_index / FPS).astype(np.float32)[:, None],
        "frame_index": frame_index[:, None],
        "episode_index": (episodes["episode_index"].to_numpy()[ep_local])[:, None],
        "index": (first + np.arange(n))[:, None],
        "task_index": episodes["task_index"].to_numpy()[ep_local][:, None],
    }
    if not np.array_equal(lengths, episodes["length"].to_numpy()):
        raise ValueError(f"{participant}: frames per trial differ from trials.parquet n_samples")
    arrays = {}
    for name, spec in FEATURES.items():
        v = values[name]
        arrays[name] = (
            pa.array(v[:, 0].astype(spec["dtype"]))
            if spec["shape"] == [1]
            else _fixed(v, spec["dtype"])
        )
    return pa.table(arrays), values, starts


def _card(info: dict, episodes: pd.DataFrame) -> str:
    """The dataset card: what the episodes are and how the numbers are framed."""
    blocks = ", ".join(f"{b} {n}" for b, n in episodes["block"].value_counts().sort_index().items())
    return f"""# HLP VR reaching demonstrations (LeRobot v3.0)

People reaching through clutter in VR (Hasan et al., ICRA 2020), tracked at {FPS} Hz:
{info["total_episodes"]} episodes (one a trial; {blocks}), {info["total_frames"]} frames, from
{episodes["participant"].nunique()} participants. Made by `hlp export lerobot` from the
project's ingest tables.

- Poses: x, y, z [m] and a unit quaternion qx, qy, qz, qw in a right-handed, z-up frame: x to
  the participant's right, y away from them, z up (Unity's recorded x, z, y; its Euler angles,
  applied z, then x, then y, conjugated into this frame). A body's quaternion keeps one sign
  along an episode. The project's Parquet tables hold the Unity numbers as recorded.
- `observation.state`: the hand, wrist, elbow and shoulder (upper-arm) trackers' poses.
- `observation.environment_state`: the target and the six obstacles (0 where absent; see
  `observation.objects_present`).
- `action`: the next frame's hand pose. `interaction`: interaction-log events under way.
- `vr_time_us`: the VR clock in microseconds (an integer, exact through any conversion);
  `trial_time`: seconds since the trial's first sample; `timestamp` is frame_index / {FPS}.
- Per episode (meta/episodes): participant, trial, block, trial_type, outcome, `success`
  (the outcome is Success), handedness, shared_trial, and `fold_<k>` (train / test) for the
  project's cross-participant folds. Failed trials out in one line:
  `dataset.meta.episodes.filter(lambda e: e["success"])`.
"""


@claims("export", out="out", inputs=("ingest_dir",))
def export(
    ingest_dir: str | Path,
    out: str | Path,
    splits: pa.Table | None = None,
    workers: int = 2,
    quiet: bool = False,
) -> ExportSummary:
    """Write the LeRobot v3.0 dataset of the ok trials under `ingest_dir` into `out`
    (replaced atomically), one participant a task; `splits`: the train stage's split
    table, kept per episode."""
    with atomic_dir(out, "export") as tmp:
        return _export(Path(ingest_dir), tmp, splits, workers, quiet)


def _values(column: pa.ChunkedArray) -> np.ndarray:
    """A data column as (n, d) numbers."""
    array = column.combine_chunks()
    if pa.types.is_fixed_size_list(array.type):
        flat = array.flatten().to_numpy(zero_copy_only=False)
        return flat.reshape(len(array), array.type.list_size)
    return array.to_numpy(zero_copy_only=False)[:, None]


def _feature_stats(name: str, files: list[str]) -> dict[str, list]:
    """`_stats` of one feature over every data file."""
    return _stats(_values(pq.ParquetDataset(files).read(columns=[name]).column(name)))


def _write_participant(
    participant: str, file_index: int, first: int, episodes: dict, ingest_dir: str, out: str
) -> list[dict]:
    """Write one participant's data file (global rows from `first`); return its episodes'
    rows of meta/episodes, with their statistics."""
    group = pd.DataFrame(episodes)
    events = ingested.interactions(ingest_dir, participant)
    table, values, starts = _participant_frames(Path(ingest_dir), participant, group, events, first)
    pq.write_table(table, Path(out) / DATA_PATH.format(chunk_index=0, file_index=file_index))
    bounds = np.append(starts, table.num_rows)
    rows = []
    for k, ep in enumerate(group.to_dict("records")):
        a, b = bounds[k], bounds[k + 1]
        row = {
            "episode_index": int(ep["episode_index"]),
            "tasks": [ep["task"]],
            "length": int(ep["length"]),
            "data/chunk_index": 0,
            "data/file_index": file_index,
            "dataset_from_index": first + int(a),
            "dataset_to_index": first + int(b),
            "meta/episodes/chunk_index": 0,
            "meta/episodes/file_index": 0,
            **{c: ep[c] for c in ep if c in EPISODE_KEYS or c.startswith("fold_")},
            "shared_trial": ep["shared_trial"],
            "success": ep["outcome"] == "Success",
        }
        for name, v in values.items():
            row.update({f"stats/{name}/{s}": x for s, x in _stats(v[a:b]).items()})
        rows.append(row)
    return rows


def _export(
    ingest_dir: Path, out: Path, splits: pa.Table | None, workers: int, quiet: bool
) -> ExportSummary:
    trials = ingested.trials(ingest_dir)
    trials = trials.filter(pc.equal(trials["status"], "ok"))
    eps = trials.select([*EPISODE_KEYS, "shared_trial", "n_samples"]).to_pandas()
    eps = eps.sort_values(["participant", "trial"], kind="stable").reset_index(drop=True)
    eps["length"] = eps.pop("n_samples").astype(np.int64)
    eps["episode_index"] = np.arange(len(eps), dtype=np.int64)
    eps["task"] = [task_text(b, o) for b, o in zip(eps["block"], eps["outcome"], strict=True)]
    tasks = list(dict.fromkeys(sorted(eps["task"])))
    eps["task_index"] = eps["task"].map({t: i for i, t in enumerate(tasks)}).astype(np.int64)
    if splits is not None:
        known = set(splits.column("participant").to_pylist())
        if not known & set(eps["participant"]):
            raise InputError(
                f"--splits: none of its participants ({', '.join(sorted(known)[:5])}...) is in "
                f"the ingest output (which has {', '.join(sorted(set(eps['participant']))[:5])}"
                "...); give the train output made from this data"
            )
        for fold in sorted(set(splits.column("fold").to_pylist())):
            rows = splits.filter(pc.equal(splits["fold"], fold)).to_pylist()
            role = {r["participant"]: r["role"] for r in rows}
            eps[f"fold_{fold}"] = eps["participant"].map(role).fillna("unused")
    (out / "meta" / "episodes" / "chunk-000").mkdir(parents=True, exist_ok=True)
    (out / "data" / "chunk-000").mkdir(parents=True, exist_ok=True)
    people = sorted(eps["participant"].unique())
    first = eps.groupby("participant", sort=True)["length"].sum().cumsum().shift(fill_value=0)
    jobs = [
        (p, k, int(first[p]), eps[eps["participant"] == p].to_dict("list"))
        for k, p in enumerate(people)
    ]
    shared = {"ingest_dir": str(ingest_dir), "out": str(out)}
    rows: dict[int, list[dict]] = {}
    for job, result in run_tasks(
        _write_participant,
        jobs,
        workers=workers,
        desc="export",
        unit="participant",
        quiet=quiet,
        shared=shared,
    ):
        rows[job[1]] = result
    episodes = pd.DataFrame([r for k in sorted(rows) for r in rows[k]])
    episodes.to_parquet(out / EPISODES_FILE, index=False)
    pd.DataFrame({"task_index": np.arange(len(tasks), dtype=np.int64)}, index=tasks).to_parquet(
        out / "meta" / "tasks.parquet"
    )
    files = [str(f) for f in sorted((out / "data").glob("*/*.parquet"))]
    done = run_tasks(  # the whole dataset's, one feature a task
        _feature_stats,
        [(name, files) for name in FEATURES],
        workers=workers,
        desc="export stats",
        unit="feature",
        quiet=quiet,
    )
    by_feature = {name: result for (name, _), result in done}
    stats = {name: by_feature[name] for name in FEATURES}
    (out / "meta" / "stats.json").write_text(json.dumps(stats, indent=2))
    total = int(eps["length"].sum())
    written = sum(pq.ParquetFile(f).metadata.num_rows for f in files)
    if written != total:
        raise ValueError(f"{out}: wrote {written} frames, trials.parquet has {total}")
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": ROBOT_TYPE,
        "total_episodes": len(episodes),
        "total_frames": total,
        "total_tasks": len(tasks),
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": FPS,
        "splits": {"train": f"0:{len(episodes)}"},
        "data_path": DATA_PATH,
        "video_path": None,
        "features": FEATURES,
    }
    (out / "meta" / "info.json").write_text(json.dumps(info, indent=4))
    (out / "README.md").write_text(_card(info, eps))
    return ExportSummary(len(episodes), total, len(tasks), len(people))
