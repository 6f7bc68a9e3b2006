"""docs/algorithm.md §12: the whole-dataset regression counts, reference mode, exactly."""

from __future__ import annotations

import json
from collections import Counter

import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

PER_PARTICIPANT = {
    "sub_06": 84, "sub_08": 84, "sub_01": 83, "sub_07": 83, "sub_26": 83, "sub_11": 82,
    "sub_02": 81, "sub_04": 80, "sub_09": 80, "sub_13": 80, "sub_16": 79, "sub_23": 79,
    "sub_12": 78, "sub_03": 75, "sub_25": 75, "sub_21": 72, "sub_14": 71, "sub_20": 65,
    "sub_22": 64, "sub_15": 63, "sub_18": 61, "sub_19": 60, "sub_24": 51, "sub_17": 39,
}  # fmt: skip


@pytest.fixture(scope="module")
def reference(full_segment):
    return json.loads((full_segment / "report.json").read_text())["modes"]["reference"]


def test_trials_and_rejections(full_segment, reference):
    demos = pq.read_table(full_segment / "reference" / "demos.parquet")
    assert demos.num_rows == 1805
    assert reference["segmented"] == 1752
    assert reference["rejected_by_reason"] == {
        "two_rows_few_moved": 38,
        "target_not_moved": 11,
        "flagged_not_moved": 4,
    }


def test_flags_and_per_participant(reference):
    assert reference["interaction"] == {"[1 1]": 970, "[1 0]": 323, "[0 0]": 247, "[0 1]": 212}
    assert reference["segmented_per_participant"] == PER_PARTICIPANT


def test_example_counts(full_segment, reference):
    e = reference["examples"]
    assert e["examples_gap"] == {"rows": 6256, "positive": 1029}
    assert e["examples_object"] == {"rows": 9030, "positive": 2475}
    assert e["examples_path"] == {"rows": 85848, "positive": 1752}
    assert e["examples_direction"]["rows"] == 2475
    assert e["examples_arm"]["rows"] == 7731
    # §6.3 and §6.5 label and category counts.
    assert e["examples_direction"]["labels"] == {
        "BL": 678,
        "FF": 527,
        "RR": 363,
        "BR": 328,
        "LL": 232,
        "FR": 184,
        "BB": 105,
        "FL": 58,
    }
    assert e["examples_direction"]["no_block_overlapped"] == 494
    assert e["examples_arm"]["dir"] == {
        "FR": 3348,
        "FL": 2578,
        "BL": 1098,
        "BR": 623,
        "FF": 79,
        "LL": 3,
        "BB": 1,
        "RR": 1,
    }
    keypoints = pq.read_table(full_segment / "reference" / "keypoints.parquet")
    assert keypoints.num_rows == 247 * 4 + 535 * 5 + 970 * 6  # K = 4 / 5 / 6 (§5.8)
    # §1.2: obstacle events among the kept objects: 1722 PickedUp and 753 Pushed.
    demos = pq.read_table(full_segment / "reference" / "demos.parquet").to_pylist()
    kinds = Counter(
        d[f"row{r}_interaction"]
        for d in demos
        for r in (1, 2)
        if d[f"row{r}_interaction"] is not None
    )
    assert kinds == {"PickedUp": 1722, "Pushed": 753}


def test_gap_flags_in_object_rows(reference):
    assert reference["gap_flags_in_object_rows"] == {
        "row1": {"0": 556, "1": 634, "2": 95, "3": 8},
        "row2": {"0": 658, "1": 494, "2": 30},
    }


def test_every_gap_row_has_exactly_one_flag(full_segment):
    demos = pq.read_table(full_segment / "reference" / "demos.parquet").to_pylist()
    for d in demos:
        if d["status"] != "segmented":
            continue
        for row in (1, 2):
            if d[f"row{row}_kind"] == "gap":
                assert sum(d["gap_flags_go"][4 * (row - 1) : 4 * row]) == 1
    # The [1 0] path labels sit on the transposed cell in reference mode (Q19): 323 trials.
    transposed = [d for d in demos if d["interaction"] == "[1 0]"]
    assert len(transposed) == 323
    assert all(d["path_i"] <= 4 and d["path_j"] >= 5 for d in transposed)


def test_corrected_mode_differs_where_documented(full_segment):
    corrected = json.loads((full_segment / "report.json").read_text())["modes"]["corrected"]
    demos = pq.read_table(full_segment / "corrected" / "demos.parquet")
    assert demos.num_rows == 1805
    # Planar motion detection (Q16) keeps more trials; nearest-block labels (Q14) remove
    # the FF defaults; the [1 0] label is on (object, gap) (Q19).
    assert corrected["segmented"] > 1752
    assert corrected["examples"]["examples_direction"]["labels"].get("FF", 0) < 527 - 400
    rows = demos.filter(pc.equal(demos["interaction"], "[1 0]")).to_pylist()
    assert rows and all(r["path_i"] >= 5 and r["path_j"] <= 4 for r in rows)
    mirrored = demos.filter(pc.equal(demos["mirrored"], True))
    assert set(mirrored.column("participant").to_pylist()) == {"sub_02", "sub_20"}
