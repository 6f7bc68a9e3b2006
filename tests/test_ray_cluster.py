"""The cluster path: a Ray cluster of two nodes (a head and a worker node, one CPU each, as
`ray start --head` and `ray start --address` make them) runs the train stage's fan-out and a
small robot sweep by address, with the results a local run gives."""

from __future__ import annotations

import subprocess

import pyarrow.parquet as pq
import pytest

from pipeline import parallel
from pipeline.cli import main
from pipeline.params import MODES, TrainParams
from tests.helpers import SMALL_TRAIN

ray_cluster_utils = pytest.importorskip("ray.cluster_utils")


@pytest.fixture(scope="module")
def cluster():
    """Two nodes of one CPU each; the address a user would give (`host:port`)."""
    c = ray_cluster_utils.Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    c.add_node(num_cpus=1)
    c.wait_for_nodes()
    yield c.address
    c.shutdown()


def test_tasks_spread_over_both_nodes(cluster):
    """Two one-CPU tasks at once fit only if both nodes take one: their runs overlap."""
    nap = (["sh", "-c", "date +%s.%N; sleep 2; date +%s.%N"],)  # a function workers import
    done = list(parallel.run_tasks(subprocess.check_output, [nap, nap], workers=2,
                                   backend="ray", address=cluster, quiet=True))  # fmt: skip
    (a0, a1), (b0, b1) = (map(float, out.split()) for _, out in done)
    assert max(a0, b0) < min(a1, b1), "the two tasks ran one after the other: one node"


def test_train_on_the_cluster_writes_the_local_files(
    cluster, sample_segment, sample_models, tmp_path
):
    from pipeline.train.run import run

    params = TrainParams(**{**SMALL_TRAIN, "backend": "ray", "ray_address": cluster})
    run(params, sample_segment, tmp_path / "models", MODES, quiet=True)
    local = sorted(p.relative_to(sample_models) for p in sample_models.rglob("*.skops"))
    assert local
    for rel in local:
        assert (tmp_path / "models" / rel).read_bytes() == (sample_models / rel).read_bytes(), rel


def test_a_sweep_on_the_cluster_gives_the_local_results(cluster, sample_models, tmp_path):
    (tmp_path / "params.yaml").write_text(
        "deploy:\n  scenes: 1\n  seeds: 1\n  power_scenes: 0\n  rerun_scenes: 0\n"
        "  conditions: [generalisation_2_5]\n  methods: [sto, line]\n"
        "  optimiser:\n    samples: 4\n    iterations: 2\n    budget_steps: 20000\n"
    )

    def deploy(name, *extra):
        out = tmp_path / name
        args = ["deploy", "--models", str(sample_models), "--out", str(out / "deployed"),
                "--reports", str(out / "reports"), "--cache", str(out / "cache"),
                "--params", str(tmp_path / "params.yaml"), "--quiet", *extra]  # fmt: skip
        assert main(args) == 0
        runs = pq.read_table(out / "deployed" / "runs.parquet").to_pandas()
        return runs.drop(columns=[c for c in runs.columns if "cpu" in c])

    here = deploy("local", "--workers", "0")
    there = deploy("cluster", "--workers", "2", "--ray-address", cluster)
    assert len(here) == 2 and here.equals(there)
