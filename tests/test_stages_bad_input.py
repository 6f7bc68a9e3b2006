"""`hlp train`, `hlp evaluate` and `hlp deploy` on bad inputs: exit status 2, one line naming
the file or key and what was expected, nothing written or lost."""

from __future__ import annotations

import shutil
import time

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from pipeline.cli import main
from tests.helpers import small_params


def _refused(capsys, args, *words) -> str:
    assert main(args) == 2, args
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    for w in words:
        assert w in err, err
    return err


def _params(tmp_path, text: str) -> str:
    path = tmp_path / "params.yaml"
    path.write_text(text)
    return str(path)


# ---- train -----------------------------------------------------------------------------------


@pytest.fixture()
def segment_copy(sample_segment, tmp_path):
    dest = tmp_path / "segmented"
    shutil.copytree(sample_segment, dest)
    return dest


def _train(inp, out, *extra):
    return ["train", "--in", str(inp), "--out", str(out), "--quiet", *extra]


@pytest.mark.parametrize(
    "text, words",
    [
        ("train:\n  folds: '5'\n", "folds: input should be a valid integer"),
        ("train:\n  path_max_rows: 10\n", "path_max_rows"),
        ("train:\n  protocol: loo\n", "protocol"),
        ("train:\n  seed: 1.5\n", "seed"),
        ("train:\n  workers: 0\n", "workers"),
        ("train:\n  segment_max_rows: 100\n", "unknown key 'segment_max_rows'"),
        ("train:\n  ray_address: localhost:6379\n", "used by the 'ray' backend only"),
        ("train:\n  backend: ray\n  ray_address: 'head node'\n", "expected 'auto', host:port"),
    ],
)
def test_train_bad_params(segment_copy, tmp_path, capsys, text, words):
    args = _train(segment_copy, tmp_path / "models", "--params", _params(tmp_path, text))
    _refused(capsys, args, words)
    assert not (tmp_path / "models").exists()


SMALL = "train:\n  train_participants: 4\n  folds: 1\n  mc_splits: 2\n  workers: 1\n"


def test_train_on_a_damaged_example_table(segment_copy, tmp_path, capsys):
    (segment_copy / "reference" / "examples_gap.parquet").write_bytes(b"not parquet")
    args = _train(segment_copy, tmp_path / "models", "--params", _params(tmp_path, SMALL))
    _refused(capsys, args, "examples_gap.parquet")
    assert not (tmp_path / "models").exists()


def test_train_on_a_table_of_the_wrong_schema(segment_copy, tmp_path, capsys):
    path = segment_copy / "reference" / "examples_object.parquet"
    table = pq.read_table(path)
    pq.write_table(table.drop_columns([table.column_names[-1]]), path)
    args = _train(segment_copy, tmp_path / "models", "--params", _params(tmp_path, SMALL))
    _refused(capsys, args, "examples_object.parquet", "missing")


def test_train_with_too_few_participants(segment_copy, tmp_path, capsys):
    args = _train(
        segment_copy,
        tmp_path / "m",
        "--params",
        _params(tmp_path, "train:\n  train_participants: 5\n"),
    )
    _refused(capsys, args, "participants cannot give 5")


def test_train_into_its_input(segment_copy, capsys):
    before = sorted(p.name for p in segment_copy.rglob("*"))
    _refused(
        capsys, _train(segment_copy, segment_copy / "reference"), "is, holds or lies in the input"
    )
    assert sorted(p.name for p in segment_copy.rglob("*")) == before


# ---- evaluate --------------------------------------------------------------------------------


def _evaluate(ingest, seg, models, tmp_path, *extra):
    return [
        "evaluate",
        "--ingest",
        str(ingest),
        "--segmented",
        str(seg),
        "--models",
        str(models),
        "--out",
        str(tmp_path / "evaluated"),
        "--reports",
        str(tmp_path / "reports"),
        "--quiet",
        "--params",
        small_params(tmp_path),
        *extra,
    ]


def test_evaluate_with_a_damaged_model(
    sample_ingest, sample_segment, sample_models, tmp_path, capsys
):
    models = tmp_path / "models"
    shutil.copytree(sample_models, models)
    target = models / "corrected" / "fold_1" / "object.skops"
    target.write_bytes(target.read_bytes()[:100])
    args = _evaluate(sample_ingest, sample_segment, models, tmp_path)
    _refused(capsys, args, "object.skops", "not those its card")
    assert not (tmp_path / "evaluated").exists()


def test_evaluate_with_a_model_of_the_wrong_mode(
    sample_ingest, sample_segment, sample_models, tmp_path, capsys
):
    models = tmp_path / "models"
    shutil.copytree(sample_models, models)
    for f in (models / "reference" / "fold_0").iterdir():
        shutil.copy(models / "corrected" / "fold_0" / f.name, f)
    args = _evaluate(sample_ingest, sample_segment, models, tmp_path)
    _refused(capsys, args, "trained in 'corrected' mode, expected 'reference'")


def test_evaluate_with_damaged_splits(
    sample_ingest, sample_segment, sample_models, tmp_path, capsys
):
    models = tmp_path / "models"
    shutil.copytree(sample_models, models)
    splits = pq.read_table(models / "splits.parquet")
    pq.write_table(
        splits.rename_columns([f"c{k}" for k in range(splits.num_columns)]),
        models / "splits.parquet",
    )
    args = _evaluate(sample_ingest, sample_segment, models, tmp_path)
    _refused(capsys, args, "splits.parquet", "missing column")


def test_evaluate_with_a_duplicated_trial(
    sample_ingest, sample_segment, sample_models, tmp_path, capsys
):
    ingest = tmp_path / "ingested"
    shutil.copytree(sample_ingest, ingest)
    trials = pq.read_table(ingest / "trials.parquet")
    pq.write_table(pa.concat_tables([trials, trials.slice(0, 1)]), ingest / "trials.parquet")
    _refused(capsys, _evaluate(ingest, sample_segment, sample_models, tmp_path), "duplicated")


# ---- deploy ----------------------------------------------------------------------------------


def _deploy(models, tmp_path, *extra):
    return [
        "deploy",
        "--models",
        str(models),
        "--out",
        str(tmp_path / "deployed"),
        "--reports",
        str(tmp_path / "reports"),
        "--cache",
        str(tmp_path / "cache"),
        "--quiet",
        *extra,
    ]


@pytest.mark.parametrize(
    "text, words",
    [
        (
            "deploy:\n  optimiser:\n    wall_cap: soon\n",
            "optimiser.wall_cap: input should be a valid number",
        ),
        ("deploy:\n  optimiser:\n    noise: 2\n", "optimiser.noise"),
        ("deploy:\n  optimiser:\n    sample: 2\n", "unknown key 'optimiser.sample'"),
        ("deploy:\n  seed: '7'\n", "seed: input should be a valid integer"),
        ("deploy:\n  scenes: 0\n", "scenes"),
        ("deploy:\n  conditions: [generalisation_3]\n", "conditions.0"),
        ("deploy:\n  methods: []\n", "methods"),
        ("deploy:\n  optimiser:\n    update: newton\n", "optimiser.update"),
        ("deploy:\n  ray_address: 3\n", "ray_address"),
        ("deploy:\n  optimiser:\n    budget_steps: true\n", "optimiser.budget_steps"),
        ("deploy:\n  seeds: 0\n", "seeds"),
        ("deploy:\n  scenes: 1000000000\n", "scenes"),
        ("deploy:\n  ray_address: 'ray://'\n", "expected 'auto', host:port or ray://host:port"),
        ("deploy:\n  ray_address: 'head:99999'\n", "a port 1-65535"),
        ("deploy:\n  ray_address: 'head:6379'\n  workers: 0\n", "workers 0 runs every run"),
    ],
)
def test_deploy_bad_params(sample_models, tmp_path, capsys, text, words):
    _refused(capsys, _deploy(sample_models, tmp_path, "--params", _params(tmp_path, text)), words)
    assert not (tmp_path / "deployed").exists() and not (tmp_path / "reports").exists()


@pytest.mark.parametrize(
    "address, words",
    [("nosuchhost.invalid:6379", "does not resolve"), ("127.0.0.1:1", "does not answer")],
)
def test_deploy_on_a_cluster_that_is_not_there(sample_models, tmp_path, capsys, address, words):
    """Refused at once, before the models are read (Ray itself would retry for minutes)."""
    t0 = time.monotonic()
    args = _deploy(tmp_path / "none", tmp_path, "--ray-address", address)
    _refused(capsys, args, f"Ray cluster at '{address}'", words)
    assert time.monotonic() - t0 < 30


def test_deploy_with_a_cache_that_is_a_file(tmp_path, capsys):
    (tmp_path / "cache").write_text("x")
    _refused(capsys, _deploy(tmp_path / "none", tmp_path), "--cache", "is not a folder")
    args = _deploy(tmp_path / "none", tmp_path)
    args[args.index("--cache") + 1] = str(tmp_path / "cache" / "below")
    _refused(capsys, args, "--cache", "is not a folder")


def test_deploy_without_models(tmp_path, capsys):
    _refused(capsys, _deploy(tmp_path / "none", tmp_path), "does not exist")


def test_deploy_with_a_missing_params_file(sample_models, tmp_path, capsys):
    args = _deploy(sample_models, tmp_path, "--params", str(tmp_path / "absent.yaml"))
    _refused(capsys, args, "absent.yaml does not exist")


def test_deploy_rrd_that_is_a_folder(sample_models, tmp_path, capsys):
    folder = tmp_path / "logs"
    folder.mkdir()
    params = _params(
        tmp_path,
        "deploy:\n  scenes: 1\n  conditions: [generalisation_2_5]\n  methods: [line]\n"
        "  power_scenes: 0\n  workers: 0\n",
    )
    args = _deploy(sample_models, tmp_path, "--params", params, "--rrd", str(folder))
    _refused(capsys, args, "--rrd", "is a folder")
    assert not (tmp_path / "deployed").exists()  # refused before any work
    report = tmp_path / "report.txt"
    report.write_text("x")
    args = _deploy(sample_models, tmp_path, "--params", params, "--reports", str(report))
    _refused(capsys, args, "--reports", "is a file")
