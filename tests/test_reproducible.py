"""The same bytes on any x86-64 CPU: segment's outputs do not depend on numpy's SIMD paths
or on OpenBLAS's kernel; every report records the versions that made it; `hlp check`
compares a reproduced run's headline numbers with the committed ones."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from pipeline import check
from pipeline.core import exact
from pipeline.errors import HlpError
from pipeline.provenance import versions

# Every optional dispatch target numpy may pick on x86-64 (unsupported ones are ignored),
# and an old OpenBLAS kernel: the outputs of a machine without AVX2 or AVX-512.
PERTURBED = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR X86_V3",
    "OPENBLAS_CORETYPE": "Nehalem",
}


def _hashes(folder) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*.parquet"))
    }


def test_the_perturbation_takes_effect():
    """The check below can fail: in the perturbed environment numpy runs its baseline code
    and OpenBLAS another kernel (both read from the libraries themselves)."""
    probe = (
        "import json, numpy, threadpoolctl; "
        "f = numpy._core._multiarray_umath.__cpu_features__; "
        "b = [i for i in threadpoolctl.threadpool_info() if i['internal_api'] == 'openblas']; "
        "print(json.dumps([[k for k in numpy._core._multiarray_umath.__cpu_dispatch__ "
        "if f.get(k)], b[0]['architecture'] if b else '']))"
    )
    env = {**os.environ, **PERTURBED}
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == [[], "Nehalem"], out.stdout


def test_segment_is_byte_identical_without_simd_and_with_another_blas_kernel(
    full_ingest, full_segment, tmp_path
):
    out = tmp_path / "segmented"
    env = {**os.environ, **PERTURBED}
    cmd = [sys.executable, "-m", "pipeline.cli", "segment", "--in", str(full_ingest)]
    done = subprocess.run([*cmd, "--out", str(out), "--quiet"], env=env, capture_output=True)
    assert done.returncode == 0, done.stderr.decode()
    expected, got = _hashes(full_segment), _hashes(out)
    assert got.keys() == expected.keys()
    assert [k for k in got if got[k] != expected[k]] == []


def test_snap_rounds_last_bit_differences_away():
    x = np.array([0.1 + 0.2, 0.3, -1e-12, np.nan, 2.5e-9])
    one_ulp = np.nextafter(x, np.inf)
    snapped = exact.snap(x)
    assert np.array_equal(snapped[:3], exact.snap(one_ulp)[:3])
    assert snapped[0] == snapped[1] == 0.3 and snapped[2] == 0.0 and np.signbit(snapped[2]) == 0
    assert np.isnan(snapped[3]) and snapped[4] == 0.0 + round(2.5e-9, exact.DECIMALS)
    d = np.array([[0.3, -0.7], [1e-3, 2.0]])
    assert np.array_equal(exact.dot2(d, (0.6, 0.8)), d[:, 0] * 0.6 + d[:, 1] * 0.8)


def test_every_report_records_its_versions(sample_segment, sample_ingest):
    for report in (sample_ingest / "report.json", sample_segment / "report.json"):
        assert json.loads(report.read_text())["versions"] == versions()
    assert {"python", "numpy", "mujoco", "dm-control", "scikit-learn"} <= set(versions())


def test_check_compares_headline_numbers(tmp_path):
    committed = tmp_path / "committed" / "reports"
    reproduced = tmp_path / "run" / "reports"
    for folder, s in ((committed, 0.6371), (reproduced, 0.6376)):
        folder.mkdir(parents=True)
        (folder / "table1_metrics.json").write_text(json.dumps({"reference": {"s_hlp": s}}))
        counts = {"generalisation_1": {"hlp": 0.5}, "trials": 1904}
        (folder / "robot_metrics.json").write_text(json.dumps(counts))
    files = ("reports/table1_metrics.json", "reports/robot_metrics.json")
    rows = check.check(str(tmp_path / "committed"), 0.001, tmp_path / "run", files)
    assert all(r["holds"] for r in rows) and len(rows) == 3
    rows = check.check(str(tmp_path / "committed"), 0.0001, tmp_path / "run", files)
    assert [r["key"] for r in rows if not r["holds"]] == ["reference.s_hlp"]
    (reproduced / "robot_metrics.json").write_text(json.dumps({"trials": 1903}))
    rows = check.check(str(tmp_path / "committed"), 0.001, tmp_path / "run", files)
    assert {r["key"] for r in rows if not r["holds"]} == {"trials", "generalisation_1.hlp"}


def test_check_holds_a_difference_of_exactly_the_tolerance_and_refuses_bad_input(tmp_path):
    for name, s in (("a", 0.637), ("b", 0.638)):
        (tmp_path / name / "reports").mkdir(parents=True)
        (tmp_path / name / "reports" / "x.json").write_text(json.dumps({"s": s}))
    files = ("reports/x.json",)
    assert check.check(str(tmp_path / "a"), 0.001, tmp_path / "b", files)[0]["holds"]
    assert not check.check(str(tmp_path / "a"), 0.0009, tmp_path / "b", files)[0]["holds"]
    for tolerance in (float("nan"), float("inf"), -0.001):
        with pytest.raises(HlpError, match="--tolerance"):
            check.check(str(tmp_path / "a"), tolerance, tmp_path / "b", files)
    with pytest.raises(HlpError, match=r"--repo .* not a folder"):
        check.check(str(tmp_path / "a"), 0.001, tmp_path / "b" / "reports" / "x.json", files)
    (tmp_path / "b" / "reports" / "x.json").write_text("[0.638]")
    with pytest.raises(HlpError, match=r"x\.json: a JSON list, expected an object"):
        check.check(str(tmp_path / "a"), 0.001, tmp_path / "b", files)


def test_check_names_a_missing_reference(tmp_path):
    (tmp_path / "reports").mkdir()
    (tmp_path / "reports" / "x.json").write_text("{}")
    with pytest.raises(Exception, match="does not exist"):
        check.check(str(tmp_path / "nowhere"), 0.001, tmp_path, ("reports/x.json",))
