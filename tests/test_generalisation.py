"""The general mode on real trials of every block: segmentation of the unstructured part,
the scoring of plans against people (known answers), where each block stands, and `hlp plan
--mode general` on a scattered scene."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from pipeline.cli import main
from pipeline.core import arm
from pipeline.core import layout as lay
from pipeline.core.segmentation import ARM_PARTS, MOVE_TYPES
from pipeline.evaluate import generalisation as gen
from pipeline.params import SegmentParams
from pipeline.plan import demos as plan_demos
from pipeline.plan import harness as planning
from pipeline.segment.run import run as segment

UNSTRUCTURED_SUCCESSES = 281  # T100-T129 of the part's 12 participants (trial_results)


@pytest.fixture(scope="module")
def general_segment(parts_ingest, tmp_path_factory):
    out = tmp_path_factory.mktemp("general") / "segmented"
    params = SegmentParams(modes=("general",), rerun_mode="general", workers=2)
    report = segment(params, parts_ingest, out, quiet=True)
    return out, report


def test_every_success_of_every_block_segments_and_counts_reconcile(parts_ingest, general_segment):
    out, report = general_segment
    demos = pq.read_table(out / "general" / "demos.parquet").to_pandas()
    trials = pq.read_table(parts_ingest / "trials.parquet").to_pandas()
    ok = trials[(trials["outcome"] == "Success") & (trials["status"] == "ok")]
    assert sorted(zip(demos["participant"], demos["trial"], strict=True)) == sorted(
        zip(ok["participant"], ok["trial"], strict=True)
    )
    assert (demos["status"] == "segmented").all(), demos.loc[demos["status"] != "segmented"]
    unstructured = demos[demos["block"] == "unstructured"]
    assert len(unstructured) == UNSTRUCTURED_SUCCESSES
    assert report["modes"]["general"]["per_block"]["unstructured"]["segmented"] == len(unstructured)
    assert unstructured["rows"].between(1, 6).all()
    # people moved several obstacles in many of these trials, and every one is kept
    assert (unstructured["moved_objects"].map(len) >= 2).mean() > 0.3


def test_moved_obstacles_come_from_the_interaction_log(parts_ingest, general_segment):
    out, _ = general_segment
    demos = pq.read_table(out / "general" / "demos.parquet").to_pandas()
    log = pq.read_table(parts_ingest / "interactions.parquet").to_pandas()
    log = log[log["interaction_type"].isin(MOVE_TYPES) & log["dominant_object"].isin(ARM_PARTS)]
    logged = log.groupby(["participant", "trial"])["non_dominant_object"].agg(set)
    for d in demos.itertuples():
        moved = set(d.moved_objects)
        assert moved <= logged.get((d.participant, d.trial), set()), (d.participant, d.trial)
        for decision, element in zip(d.decisions, d.elements, strict=True):
            if decision == "object":
                assert element in moved
            else:
                assert element.startswith("gap ")


# ---- scoring against the person ----------------------------------------------------------------


def _demo(scene, choices, moved, mirrored=False):
    lengths, config, joints = arm.typical_start_state(scene.start)
    return plan_demos.TestDemo(
        "sub_01", 1, "unstructured", mirrored, scene, lengths, config, joints,
        tuple(choices), frozenset(moved), plan_demos.scene_key(scene, mirrored),
    )  # fmt: skip


SCATTERED = lay.layout(
    [[0.0, -0.1, 0.1, 0.05], [0.2, -0.1, 0.1, 0.05], [-0.1, 0.06, 0.1, 0.05]],
    ["a", "b", "c"],
    (0.0, 0.175),
    (0.0, -0.25),
)


def test_score_known_answers():
    human = [("gap", 1), ("object", 4), ("object", 5)]
    demo = _demo(SCATTERED, human, {4, 5})
    same = planning.score(demo, human, {4, 5})
    assert {k: same[k] for k in ("s_hlp", "i_d", "i_e", "exact", "jaccard")} == {
        "s_hlp": 1.0, "i_d": 1.0, "i_e": 1.0, "exact": True, "jaccard": 1.0
    }  # fmt: skip
    # row 1 the same decision through another gap, row 3 a gap instead of the obstacle
    other = [("gap", 2), ("object", 4), ("gap", 7)]
    s = planning.score(demo, other, {4})
    assert s["s_hlp"] == pytest.approx((1 * (1 + 0) + 1 * (1 + 1) + 0) / 6)
    assert s["i_d"] == pytest.approx(2 / 3) and s["i_e"] == pytest.approx(1 / 3)
    assert s["exact"] is False and s["jaccard"] == pytest.approx(1 / 2)
    assert planning.score(_demo(SCATTERED, [], set()), [], set())["s_hlp"] == 1.0


def test_random_plan_picks_a_valid_element_of_every_row():
    demo = _demo(SCATTERED, [("gap", 0)] * SCATTERED.rows, set())
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(200):
        plan = planning.random_plan(demo, rng)
        assert len(plan) == SCATTERED.rows
        for r, (kind, i) in enumerate(plan):
            gaps, obstacles = SCATTERED.row_elements(r)
            assert i in (gaps if kind == "gap" else obstacles)
            seen.add((r, kind, i))
    rows = range(SCATTERED.rows)
    assert len(seen) == sum(sum(map(len, SCATTERED.row_elements(r))) for r in rows)


def test_majority_of_others_is_read_in_the_mirrored_scene_the_other_way():
    mirrored = lay.layout(
        [[-x, z, w, d] for x, z, w, d in SCATTERED.obstacles_c], ["a", "b", "c"],
        (0.0, 0.175), (0.0, -0.25),
    )  # fmt: skip
    assert plan_demos.scene_key(mirrored, True) == plan_demos.scene_key(SCATTERED, False)
    gaps = SCATTERED.row_elements(0)[0]
    others = [((("gap", int(gaps[0])),) + (("object", 2),) * (SCATTERED.rows - 1))] * 3
    demo = _demo(mirrored, [("gap", 0)] * SCATTERED.rows, set(), mirrored=True)
    vote = planning.majority_plan(demo, others)
    mirrored_gaps = mirrored.row_elements(0)[0]
    assert vote[0] == ("gap", int(mirrored_gaps[-1]))  # the leftmost is now the rightmost
    assert all(v == ("object", 2) for v in vote[1:])


def _rows(block, method, exact, s_hlp, fold=0, n=4, plan="gap 1 > Long"):
    return [
        {
            "block": block,
            "method": method,
            "fold": fold,
            "participant": f"sub_0{k}",
            "trial": k,
            "rows": 2,
            "s_hlp": s_hlp,
            "i_d": s_hlp,
            "i_e": s_hlp,
            "exact": k < exact * n,
            "jaccard": 1.0,
            "ood_rows": 0,
            "plan_seconds": 0.01,
            "human": "gap 2 > gap 5",
            "plan": plan,
            "moved_human": 0,
            "moved_plan": plan.count(" > ") + 1 - plan.count("gap "),
        }
        for k in range(n)
    ]


def test_report_targets_are_measured_not_assumed():
    rows = []
    for block, hlp_exact, line_exact, s in (
        ("structured", 0.75, 0.5, 0.8),
        ("unstructured", 0.5, 0.5, 0.7),
    ):
        rows += _rows(block, "hlp", hlp_exact, s, plan="Long > Med")
        rows += _rows(block, "line", line_exact, 0.6)
        rows += _rows(block, "random", 0.0, 0.3)
        rows += _rows(block, "hlp_oracle", 1.0, 1.0)
    df = pd.DataFrame(rows)
    demos = pd.DataFrame(
        {
            "participant": [f"sub_0{k}" for k in range(4)] * 2,
            "trial": list(range(4)) * 2,
            "block": ["structured"] * 4 + ["unstructured"] * 4,
            "status": ["segmented"] * 8,
            "reason_code": [None] * 8,
        }
    )
    report = gen.report(df, demos, [[f"sub_0{k}" for k in range(4)]])
    t = report["standing"]
    assert t["structured"]["exact_minus_line"] == pytest.approx(0.25)
    assert t["unstructured"]["exact_minus_line"] == pytest.approx(0.0)
    assert t["structured"]["s_hlp_minus_line"] == pytest.approx(0.2)
    assert t["structured"]["planned_share"] == 1.0
    assert t["structured"]["ceiling"] and t["unstructured"]["ceiling"] is None  # one person each
    assert "| unstructured | 1.000 | " in gen.markdown(report)
    assert "none: each layout done by one person" in gen.markdown(report)
    structured = report["blocks"]["structured"]
    assert structured["human"] == {"object_row_share": 0.0, "moved_mean": 0.0}
    assert structured["methods"]["hlp"]["object_row_share"] == 1.0
    assert structured["methods"]["hlp"]["moved_mean"] == 2.0
    assert structured["methods"]["line"]["object_row_share"] == 0.5
    assert (
        "| structured | 0.00 | 1.00 | – | 0.50 | 0.50 | 0.00 | 2.00 | – | 1.00 | 1.00 | 0.200 |"
        in (gen.markdown(report))
    )


# ---- hlp plan --mode general ---------------------------------------------------------------------


def test_plan_general_mode_plans_a_scattered_scene(sample_models, tmp_path, capsys):
    scene = {
        "obstacles": [
            {"name": "a", "x": -0.15, "z": -0.12, "width": 0.06, "depth": 0.05},
            {"name": "b", "x": 0.05, "z": -0.10, "width": 0.12, "depth": 0.05},
            {"name": "c", "x": 0.02, "z": -0.01, "width": 0.05, "depth": 0.10},
            {"name": "d", "x": 0.18, "z": 0.04, "width": 0.08, "depth": 0.04},
            {"name": "e", "x": -0.08, "z": 0.08, "width": 0.10, "depth": 0.05},
            {"name": "f", "x": 0.25, "z": 0.2, "width": 0.05, "depth": 0.05},
        ],
        "target": {"x": 0.1, "z": 0.17},
        "start": {"x": -0.05, "z": -0.25},
    }
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(scene))
    models = sample_models / "general" / "fold_0"
    assert main(["plan", str(path), "--mode", "general", "--models", str(models)]) == 0
    out = json.loads(capsys.readouterr().out)
    n_rows = len(out["rows"])
    assert n_rows >= 3  # the scattered obstacles form more than the lab's two rows
    assert len(out["decisions"]) == len(out["elements"]) == n_rows
    assert {o for r in out["rows"] for o in r["obstacles"]} <= set("abcde")  # f: past the target
    assert set(out["moved"]) <= set("abcde")
    assert isinstance(out["out_of_distribution"], bool)
    assert out["keypoints"][-1]["action"] == "target"
    # the two-row modes refuse it and say which mode plans it
    assert main(["plan", str(path), "--models", str(sample_models / "reference" / "fold_0")]) == 2
    assert "--mode general" in capsys.readouterr().err
