"""Shared fixtures: the real dataset (found through HLP_DATASET) and small copies of it."""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import pytest

from pipeline.params import MODES, IngestParams
from tests.helpers import SMALL_TRAIN

REPO = Path(__file__).resolve().parents[1]
DATASET_DIR = Path(os.environ.get("HLP_DATASET", REPO.parent / "shared" / "data"))
SAMPLE_ZIP = DATASET_DIR / "hlp-vr-sample.zip"
FULL_ZIP = DATASET_DIR / "hlp-vr-dataset-T001-T099.zip"


ARCHIVES = (SAMPLE_ZIP, FULL_ZIP, DATASET_DIR / "hlp-vr-unstructured-part.zip")


def pytest_sessionstart(session):
    """The suite tests real data: without it, fail loudly rather than pass on skips
    (HLP_ALLOW_MISSING_DATASET=1 runs what can run, the rest skipped)."""
    missing = [str(p) for p in ARCHIVES if not p.exists()]
    if missing and os.environ.get("HLP_ALLOW_MISSING_DATASET") != "1":
        pytest.exit(
            f"the dataset is missing ({', '.join(missing)}): put it in {DATASET_DIR} or set "
            "HLP_DATASET to its folder (HLP_ALLOW_MISSING_DATASET=1 skips what needs it)",
            returncode=4,
        )


def _need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"dataset file {path} is absent (set HLP_DATASET to the folder holding it)")
    return path


@pytest.fixture(scope="session")
def sample_zip() -> Path:
    return _need(SAMPLE_ZIP)


@pytest.fixture(scope="session")
def full_zip() -> Path:
    return _need(FULL_ZIP)


def copy_trials(sample: Path, dest: Path, participant: str, trials: list[int]) -> Path:
    """Unpack real files of a few trials of one participant into `dest`/dataset.

    trial_results.csv keeps only the rows of the copied trials, as the archives do.
    """
    root = dest / "dataset"
    wanted = [f"dataset/{participant}/T{t:03d}/" for t in trials]
    with zipfile.ZipFile(sample) as zf:
        for name in zf.namelist():
            if name == "dataset/participant_list.csv" or any(name.startswith(w) for w in wanted):
                zf.extract(name, dest)
        results = zf.read(f"dataset/{participant}/trial_results.csv").decode().splitlines()
    header, rows = results[0], results[1:]
    keep = [r for r in rows if int(r.split(",")[4]) in trials]
    (root / participant / "trial_results.csv").write_text("\n".join([header, *keep]) + "\n")
    return root


@pytest.fixture()
def small_tree(sample_zip, tmp_path) -> Path:
    """sub_01 trials 10, 11, 12 (real files), unpacked."""
    return copy_trials(sample_zip, tmp_path / "src", "sub_01", [10, 11, 12])


@pytest.fixture(scope="session")
def sample_ingest(sample_zip, tmp_path_factory) -> Path:
    """The sample archive ingested once (with its rerun recording) for read-back tests."""
    from pipeline.ingest.run import run

    out = tmp_path_factory.mktemp("ingest") / "ingested"
    run(IngestParams(workers=2), sample_zip, out, rrd_path=out.parent / "ingest.rrd", quiet=True)
    return out


@pytest.fixture(scope="session")
def full_ingest(full_zip, tmp_path_factory) -> Path:
    """The full archive ingested once (about 20 s on 2 cores)."""
    from pipeline.ingest.run import run

    out = tmp_path_factory.mktemp("full") / "ingested"
    run(IngestParams(workers=2), full_zip, out, quiet=True)
    return out


@pytest.fixture(scope="session")
def unstructured_zip() -> Path:
    return _need(DATASET_DIR / "hlp-vr-unstructured-part.zip")


@pytest.fixture(scope="session")
def parts_ingest(sample_zip, unstructured_zip, tmp_path_factory) -> Path:
    """The sample and the unstructured part (T100-T129 of 12 participants) ingested as one."""
    from pipeline.ingest.run import run

    out = tmp_path_factory.mktemp("parts") / "ingested"
    run(IngestParams(workers=2), [sample_zip, unstructured_zip], out, quiet=True)
    return out


@pytest.fixture(scope="session")
def sample_segment(sample_ingest, tmp_path_factory) -> Path:
    """The sample ingest segmented in both modes, with its rerun recording."""
    from pipeline.params import SegmentParams
    from pipeline.segment.run import run
    from pipeline.segment.view import save_segment_recording

    out = tmp_path_factory.mktemp("segment") / "segmented"
    params = SegmentParams(workers=2)
    run(params, sample_ingest, out, quiet=True)
    save_segment_recording(
        sample_ingest, params.rerun_demos, "reference", out.parent / "segment.rrd"
    )
    return out


@pytest.fixture(scope="session")
def full_segment(full_ingest, tmp_path_factory) -> Path:
    """The full archive segmented in both modes (about 20 s on 2 cores)."""
    from pipeline.params import SegmentParams
    from pipeline.segment.run import run

    out = tmp_path_factory.mktemp("full_segment") / "segmented"
    run(SegmentParams(workers=2), full_ingest, out, quiet=True)
    return out


@pytest.fixture(scope="session")
def sample_models(sample_segment, tmp_path_factory) -> Path:
    """Models of every mode trained on the sample (5 participants, 4/1 splits, 2 folds,
    small caps)."""
    from pipeline.params import TrainParams
    from pipeline.train.run import run

    out = tmp_path_factory.mktemp("models") / "models"
    run(TrainParams(**SMALL_TRAIN), sample_segment, out, MODES, quiet=True)
    return out
