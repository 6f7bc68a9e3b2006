"""`hlp export lerobot`: the ingested trials as a LeRobot v3.0 dataset, checked against the
Parquet tables, and opened by LeRobot's own `LeRobotDataset` in its own environment
(`scripts/lerobot_env.sh` makes it in .venv-lerobot, as CI does; or HLP_LEROBOT_PYTHON)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation

from pipeline import ingested
from pipeline.cli import main
from pipeline.dataset import POSE_FIELDS
from pipeline.export import lerobot

SWAP = np.array([[1.0, 0, 0], [0, 0, 1], [0, 1, 0]])  # Unity <-> display

REPO = Path(__file__).resolve().parents[1]
LOADER = REPO / "scripts" / "lerobot_load.py"
VENV_PYTHON = REPO / ".venv-lerobot" / "bin" / "python"  # what scripts/lerobot_env.sh makes


@pytest.fixture(scope="module")
def exported(sample_ingest, sample_models, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("lerobot") / "dataset"
    assert main(["export", "lerobot", "--in", str(sample_ingest), "--out", str(out),
                 "--splits", str(sample_models)]) == 0  # fmt: skip
    return out


def _data(root: Path) -> pd.DataFrame:
    files = sorted((root / "data").glob("*/*.parquet"))
    return pq.ParquetDataset(files).read().to_pandas()


def _expected(ingest: Path, participant: str, trial: int) -> dict[str, np.ndarray]:
    """The frames table's poses as the export should hold them, computed independently:
    positions reordered (x, z, y), rotations by scipy from Unity's Euler order."""
    frames = ingested.trial_frames(ingest, participant, trial)

    def unity(bodies):
        cols = [frames.column(f"{b}_{f}").to_numpy(zero_copy_only=False) for b in bodies
                for f in POSE_FIELDS]  # fmt: skip
        return np.column_stack(cols).astype(np.float64).reshape(frames.num_rows, len(bodies), 6)

    return {
        "arm": unity(lerobot.ARM),
        "env": unity(lerobot.ENVIRONMENT),
        "time": frames.column("time").to_numpy(),
    }


def _check_poses(got: np.ndarray, unity: np.ndarray) -> None:
    """got (n, bodies * 7) float32 against Unity poses (n, bodies, 6), where present."""
    n, k, _ = unity.shape
    got = got.reshape(n, k, 7).astype(np.float64)
    present = ~np.isnan(unity).any(axis=2)
    assert np.array_equal(got[present][:, :3], unity[present][:, [0, 2, 1]].astype(np.float32))
    assert (got[~present] == 0).all()
    euler = unity[present][:, 3:]
    rot = Rotation.from_euler("YXZ", euler[:, [1, 0, 2]], degrees=True).as_matrix()
    want = SWAP @ rot @ SWAP
    assert np.abs(Rotation.from_quat(got[present][:, 3:]).as_matrix() - want).max() < 1e-5
    q = got[..., 3:]
    both = present[1:] & present[:-1]
    assert (np.einsum("ijk,ijk->ij", q[1:], q[:-1])[both] > 0).all()  # no sign jumps


def test_info_episodes_and_tasks_follow_the_format(exported, sample_ingest, sample_models):
    info = json.loads((exported / "meta" / "info.json").read_text())
    trials = ingested.trials(sample_ingest)
    ok = trials.filter(pc.equal(trials["status"], "ok"))
    assert info["codebase_version"] == "v3.0" and info["fps"] == 90
    assert info["total_episodes"] == ok.num_rows == 110
    assert info["total_frames"] == pc.sum(ok["n_samples"]).as_py() == 53736
    episodes = pd.read_parquet(exported / lerobot.EPISODES_FILE)
    assert episodes["episode_index"].tolist() == list(range(110))
    assert (
        episodes["dataset_to_index"] - episodes["dataset_from_index"] == episodes["length"]
    ).all()
    assert (
        episodes["dataset_from_index"].iloc[1:].tolist()
        == episodes["dataset_to_index"].iloc[:-1].tolist()
    )
    # Participants and the train stage's folds travel with each episode.
    splits = pq.read_table(sample_models / "splits.parquet").to_pandas()
    folds = [c for c in episodes.columns if c.startswith("fold_")]
    assert folds == [f"fold_{k}" for k in sorted(splits["fold"].unique())]
    for _, s in splits.iterrows():
        mine = episodes[episodes["participant"] == s["participant"]]
        assert (mine[f"fold_{s['fold']}"] == s["role"]).all()
    outcomes = ok.to_pandas().set_index(["participant", "trial"])["outcome"]
    keys = list(zip(episodes["participant"], episodes["trial"], strict=True))
    want = outcomes.loc[keys] == "Success"
    assert episodes["success"].tolist() == want.tolist() and 0 < want.sum() < len(want)
    tasks = pd.read_parquet(exported / "meta" / "tasks.parquet")
    assert info["total_tasks"] == len(tasks)
    row = episodes[(episodes["participant"] == "sub_01") & (episodes["trial"] == 25)].iloc[0]
    assert row["tasks"].tolist() == [lerobot.task_text("structured", "Success")]
    stats = json.loads((exported / "meta" / "stats.json").read_text())
    assert set(stats) == set(lerobot.FEATURES)
    assert len(stats["observation.state"]["q99"]) == 28
    assert stats["index"]["max"] == [53735]


def test_every_frame_round_trips_against_the_parquet_tables(exported, sample_ingest):
    data = _data(exported)
    episodes = pd.read_parquet(exported / lerobot.EPISODES_FILE)
    assert data["index"].tolist() == list(range(len(data)))
    for _, ep in episodes.iterrows():
        rows = data.iloc[ep["dataset_from_index"] : ep["dataset_to_index"]]
        want = _expected(sample_ingest, ep["participant"], ep["trial"])
        assert (rows["episode_index"] == ep["episode_index"]).all()
        assert rows["frame_index"].tolist() == list(range(ep["length"]))
        state = np.stack(rows["observation.state"])
        _check_poses(state, want["arm"])
        _check_poses(np.stack(rows["observation.environment_state"]), want["env"])
        present = ~np.isnan(want["env"]).any(axis=2)
        assert np.array_equal(np.stack(rows["observation.objects_present"]), present)
        vr_time_us = rows["vr_time_us"].to_numpy()
        assert np.array_equal(vr_time_us, np.round(want["time"] * 1e6).astype(np.int64))
        trial_time = rows["trial_time"].to_numpy().astype(np.float64)
        assert np.abs(trial_time - (want["time"] - want["time"][0])).max() < 4e-6
        assert np.array_equal(rows["timestamp"], (np.arange(ep["length"]) / 90).astype(np.float32))
        action = np.stack(rows["action"])
        assert np.array_equal(action[:-1], state[1:, :7])
        assert np.array_equal(action[-1], state[-1, :7])


def test_interaction_flags_follow_the_interaction_log(exported, sample_ingest):
    data = _data(exported)
    episodes = pd.read_parquet(exported / lerobot.EPISODES_FILE)
    ep = episodes[(episodes["participant"] == "sub_01") & (episodes["trial"] == 25)].iloc[0]
    rows = data.iloc[ep["dataset_from_index"] : ep["dataset_to_index"]]
    time = _expected(sample_ingest, "sub_01", 25)["time"]
    assert np.array_equal(rows["vr_time_us"].to_numpy(), np.round(time * 1e6).astype(np.int64))
    flags = np.stack(rows["interaction"])
    events = ingested.interactions(sample_ingest, "sub_01").to_pandas()
    events = events[events["trial"] == 25]
    for j, kind in enumerate(lerobot.INTERACTIONS):
        want = np.zeros(len(time), dtype=bool)
        for _, e in events[events["interaction_type"] == kind].iterrows():
            end = np.inf if pd.isna(e["end_time"]) else e["end_time"]
            want |= (time >= e["start_time"]) & (time < end)
        assert np.array_equal(flags[:, j], want), kind
    assert flags[:, lerobot.INTERACTIONS.index("Pushed")].any()


def _load_with_lerobot(root: Path, out: Path) -> dict:
    python = os.environ.get("HLP_LEROBOT_PYTHON") or (VENV_PYTHON.exists() and str(VENV_PYTHON))
    if not python:
        pytest.skip(
            "no LeRobot environment: run scripts/lerobot_env.sh (or set HLP_LEROBOT_PYTHON)"
        )
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_HOME": str(out / "hf")}
    subprocess.run([python, str(LOADER), str(root), str(out)], check=True, env=env)
    return json.loads((out / "loaded.json").read_text())


def _round_trip(root: Path, out: Path) -> dict:
    """LeRobotDataset's frames and episodes against the exported files, value for value."""
    loaded = _load_with_lerobot(root, out)
    info = json.loads((root / "meta" / "info.json").read_text())
    assert loaded["len"] == loaded["num_frames"] == info["total_frames"]
    assert loaded["num_episodes"] == info["total_episodes"]
    assert loaded["fps"] == 90 and set(lerobot.FEATURES) <= set(loaded["features"])
    frames = pq.read_table(out / "frames.parquet")
    files = sorted((root / "data").glob("*/*.parquet"))
    written = pq.ParquetDataset(files).read()
    for name in lerobot.FEATURES:
        got, want = frames.column(name).combine_chunks(), written.column(name).combine_chunks()
        if hasattr(want, "flatten"):
            got, want = got.flatten(), want.flatten()
        assert np.array_equal(
            got.to_numpy(zero_copy_only=False), want.to_numpy(zero_copy_only=False)
        ), name
    episodes = pq.read_table(out / "episodes.parquet").to_pandas()
    assert episodes["length"].sum() == info["total_frames"]
    item = loaded["items"]["1"]
    assert item["index"] == 1 and item["frame_index"] == 1 and isinstance(item["task"], str)
    assert len(item["observation.state"]) == 28
    return loaded


def test_lerobot_dataset_loads_it_and_every_value_round_trips(exported, tmp_path):
    loaded = _round_trip(exported, tmp_path / "loaded")
    assert loaded["lerobot_codebase_version"] == "v3.0"
    assert loaded["len"] == 53736


def test_the_full_archive_exports_and_loads(full_ingest, tmp_path):
    out = tmp_path / "dataset"
    summary = lerobot.export(full_ingest, out)
    trials = ingested.trials(full_ingest)
    ok = trials.filter(pc.equal(trials["status"], "ok"))
    assert summary.episodes == ok.num_rows and summary.frames == pc.sum(ok["n_samples"]).as_py()
    _round_trip(out, tmp_path / "loaded")


def test_export_refuses_a_folder_that_is_not_its_own(sample_ingest, tmp_path, capsys):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "notes.txt").write_text("mine")
    assert (
        main(["export", "lerobot", "--in", str(sample_ingest), "--out", str(tmp_path / "x")]) == 2
    )
    assert "not an output of `hlp export`" in capsys.readouterr().err


def test_export_refuses_splits_of_others(sample_ingest, sample_models, tmp_path, capsys):
    splits = pq.read_table(sample_models / "splits.parquet")
    renamed = pc.binary_join_element_wise("sub_", splits["participant"], "_elsewhere", "")
    other = tmp_path / "models"
    other.mkdir()
    i = splits.schema.get_field_index("participant")
    pq.write_table(splits.set_column(i, splits.schema.field(i), renamed), other / "splits.parquet")
    shutil.copy(sample_models / ".hlp-output.json", other)
    argv = ["export", "lerobot", "--in", str(sample_ingest), "--out", str(tmp_path / "d")]
    assert main([*argv, "--splits", str(other)]) == 2
    err = capsys.readouterr().err
    assert "--splits: none of its participants" in err and not (tmp_path / "d").exists()
