"""docs/algorithm.md §11: worked examples from real trials, matched to 1e-4."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.core import arm, planner
from pipeline.core import examples as ex
from pipeline.core import taskspace as ts
from pipeline.core.modes import quirks
from pipeline.core.segmentation import segment_trial
from tests.helpers import load_demo

REF = quirks("reference")
TOL = 1e-4


def planner_time_paths(scene):
    """Path features of all 7 x 7 row-element pairs with the planner's normaliser (Q40)."""
    elements = ts.row_elements(scene, 0), ts.row_elements(scene, 1)
    return ts.path_features(
        scene, *elements, ex.ROW_ELEMENT_IS_OBJECT, ex.ROW_ELEMENT_IS_OBJECT, ts.DIAG_T
    )


def close(actual, expected, tol=TOL):
    np.testing.assert_allclose(np.asarray(actual, dtype=float), expected, atol=tol, rtol=0)


@pytest.fixture(scope="module")
def t025(sample_ingest):
    demo = load_demo(sample_ingest, "sub_01", 25)
    return demo, segment_trial(demo.inp, REF)


def test_t025_scene_and_gaps(t025):
    demo, _ = t025
    scene = demo.inp.scene
    close(scene.row_y, [-0.105, 0.055])
    gaps = scene.gaps_bl
    close(gaps[:, 0], [-0.37, -0.2425, -0.0025, 0.2525, -0.37, 0.0175, 0.1775, 0.2825])
    close(gaps[:, 1], [-0.13] * 4 + [0.03] * 4)
    close(gaps[:, 2], [0.0775, 0.09, 0.155, 0.1175, 0.2375, 0.11, 0.005, 0.0875])
    assert len(demo.inp.hand) == 665
    assert demo.inp.time[0] == pytest.approx(352.6778)


def test_t025_decision_periods_and_arm(t025):
    demo, seg = t025
    assert seg.goal == 575
    close(demo.inp.hand[575], [0.0018, 0.1482])
    assert seg.gap_flags.tolist() == [0] * 8
    assert seg.interaction == (1, 1)
    assert seg.moved == ("FailOnTouchObstacleLong", "FailOnTouchObstacleLong-1")
    assert [(e.obj, e.kind, e.start_time) for e in seg.pick_push] == [
        ("FailOnTouchObstacleLong", "Pushed", 354.1222),
        ("FailOnTouchObstacleLong-1", "Pushed", 356.5778),
        ("Target", "Pushed", 358.8222),
        ("Target", "PickedUp", 359.2087),
    ]
    assert seg.pick_push[-1].end_time is None
    assert seg.periods == {
        "FailOnTouchObstacleLong": (163, 194),
        "FailOnTouchObstacleLong-1": (365, 469),
        "Target": (605, 664),
    }
    l0 = np.linalg.norm(demo.inp.shoulder[0] - demo.inp.elbow[0])
    assert l0 == pytest.approx(0.135853, abs=TOL)
    assert seg.lengths.l_se == pytest.approx(0.185080, abs=TOL)
    assert seg.lengths.l_eh == pytest.approx(0.238027, abs=TOL)
    assert seg.lengths.total == pytest.approx(0.423107, abs=TOL)
    neck = arm.neck(demo.inp.shoulder, demo.inp.elbow)
    close(neck[0], [0.00205, -0.567])


def test_t025_keypoints(t025):
    _, seg = t025
    close(
        [k.config for k in seg.keypoints],
        [
            [1.24486, 2.98155],
            [1.44965, 2.51333],
            [1.32866, 2.64333],
            [1.46036, 2.80044],
            [1.34572, 2.74283],
            [1.40261, 3.05104],
        ],
    )
    assert [k.direction for k in seg.keypoints] == ["--", "FL", "FL", "FR", "FL", "FR"]
    close(
        [k.displacement for k in seg.keypoints],
        [
            [0, 0],
            [-0.14110, 0.29496],
            [-0.10754, 0.07469],
            [0.22146, 0.29023],
            [-0.13850, 0.01182],
            [0.17891, 0.27511],
        ],
    )
    assert [k.sample for k in seg.keypoints] == [0, 163, 194, 365, 469, 575]


def test_t025_object_examples(t025):
    demo, seg = t025
    features, labels = ex.object_examples(seg, demo.inp.scene)
    close(
        features,
        [
            [0.26143, 0.36272, 0.11736, 0.62142, -0.94466, 0.91875, 0],
            [0.31938, 0.40648, 0.07422, 2.64487, -2.33337, 1.0, 0],
            [0.17258, 0.30496, 0.16597, 2.06165, -1.84082, 0.92083, 0.02362],
            [0.32579, 0.13967, 0.16597, 1.75713, -2.01764, 0.93889, 0.04461],
            [0.35794, 0.20369, 0.07422, 1.10715, -0.66669, 0.88333, 0],
            [0.40256, 0.27464, 0.11736, 0.91947, -0.47647, 0.83333, 0],
        ],
    )
    assert labels.tolist() == [0, 0, 1, 1, 0, 0]
    assert ex.gap_examples(seg, demo.inp.scene) is None  # [1 1] trials give no Cg examples


def test_t025_free_fractions(t025):
    demo, _ = t025
    scene = demo.inp.scene
    expected = {
        0: [1, 1, 1, 0.7833, 0.7833, 1, 0.7833, 1],
        2: [1, 1, 0.7444, 0.6889, 1, 0.9667, 1, 0.9667],
        3: [1, 1, 1, 0.5111, 1, 1, 1, 1],
        4: [1, 1, 1, 0.0667, 1, 1, 1, 1],
        5: [1, 1, 0.6667, 0.6667, 0.6667, 1, 0.6667, 1],
    }
    for index, free in expected.items():
        close(ts.direction_free(scene, index), free, tol=1e-4 + 5e-5)
    close(ts.direction_free(scene, 3, test_time=True), [0.98111, 1, 1, 0.51111, 0.99778, 1, 1, 1])


def test_t025_direction_examples(t025):
    demo, seg = t025
    d = ex.direction_examples(seg, demo.inp.scene, demo.final_positions, REF)
    assert [(e.obj, e.hand_dir, e.target_dir, e.label) for e in d] == [
        ("FailOnTouchObstacleLong", "FL", "FR", "FF"),
        ("FailOnTouchObstacleLong-1", "FR", "FR", "LL"),
    ]
    close(demo.final_positions["FailOnTouchObstacleLong"], [-0.1314, -0.0523])
    close(demo.final_positions["FailOnTouchObstacleLong-1"], [-0.1158, 0.0580])


def test_t025_path_examples(t025):
    demo, seg = t025
    features, labels = ex.path_examples(seg, demo.inp.scene, REF)
    assert np.argwhere(labels).tolist() == [[6, 4]]  # (I, J) = (7, 5)
    close(
        features[0],
        [
            [0.10811, 0.5, 0, 0],
            [0.54561, 2.52344, 0.07402, 0.13514],
            [0.69088, 3.19531, 0.16679, 0.13514],
            [0.88851, 4.10937, 0.17452, 0.13514],
            [0.36993, 1.71094, 0.01730, 0],
            [0.65372, 3.02344, 0.07659, 0.13514],
            [0.76182, 3.52344, 0.15308, 0.13514],
        ],
    )
    test = planner_time_paths(demo.inp.scene)
    close(test[6, :, 0], [0.18238, 0.15745, 0.27029, 0.4238, 0.02099, 0.24142, 0.3254])
    close(test[6, :, 1], [-1.08594, 0.9375, 1.60937, 2.52344, 0.125, 1.4375, 1.9375])
    close(test[6, :, 2], [0, 0, 0.09027, 0.03909, 0, 0, 0.01299])
    close(test[6, :, 3], [0, 0.10497, 0.10497, 0.10497, 0, 0.10497, 0.10497])


def test_t025_arm_examples(t025):
    _, seg = t025
    current, dist, direction, nxt = ex.arm_examples(seg, REF)
    close(current[0], [1.24486, 2.98155])
    close(
        dist,
        [
            [-0.33348, 0.69713],
            [-0.25416, 0.17652],
            [0.52341, 0.68596],
            [-0.32734, 0.02793],
            [0.42286, 0.65021],
        ],
    )
    assert direction == ["FL", "FL", "FR", "FL", "FR"]
    close(nxt[-1], [1.40261, 3.05104])
    # Corrected mode normalises once (Q7): the displacements themselves.
    _, dist_once, _, _ = ex.arm_examples(seg, quirks("corrected"))
    close(dist_once, np.array([k.displacement for k in seg.keypoints[1:]]))


@pytest.fixture(scope="module")
def t012(sample_ingest):
    demo = load_demo(sample_ingest, "sub_01", 12)
    return demo, segment_trial(demo.inp, REF)


def test_t012_gaps_flags_and_keypoints(t012):
    demo, seg = t012
    scene = demo.inp.scene
    close(scene.gaps_bl[:, 0], [-0.37, -0.2175, -0.1225, 0.0575, -0.37, -0.0775, 0.0275, 0.3275])
    close(scene.gaps_bl[:, 2], [0.0525, 0.045, 0.03, 0.3125, 0.1925, 0.055, 0.15, 0.0425])
    close(
        scene.gap_centres[:, 0],
        [-0.34375, -0.195, -0.1075, 0.21375, -0.27375, -0.05, 0.1025, 0.34875],
    )
    assert len(demo.inp.hand) == 371 and seg.goal == 229
    assert seg.gap_flags.tolist() == [0, 0, 0, 1, 0, 0, 1, 0]
    assert seg.selected_gaps == (4, 7)
    assert [k.sample for k in seg.keypoints] == [0, 127, 165, 229]
    close(demo.inp.hand[127], [0.1398, -0.1272])
    close(demo.inp.hand[165], [0.1056, 0.0313])
    assert seg.periods == {"Target": (243, 370)}
    assert seg.lengths.total == pytest.approx(0.415843, abs=TOL)
    close(
        [k.config for k in seg.keypoints],
        [[1.28265, 2.84637], [1.65237, 2.71160], [1.50741, 2.81655], [1.31954, 2.94498]],
    )
    assert [k.direction for k in seg.keypoints] == ["--", "FR", "FL", "FL"]
    close(
        [k.displacement for k in seg.keypoints],
        [[0, 0], [0.32560, 0.31093], [-0.08224, 0.38115], [-0.16376, 0.29867]],
    )


def test_t012_gap_and_path_examples(t012):
    demo, seg = t012
    features, labels = ex.gap_examples(seg, demo.inp.scene)
    close(
        features,
        [
            [0.39161, 0.46538, 0.07610, 2.74242, -2.45805],
            [0.25507, 0.35816, 0.07061, 2.50221, -2.17912],
            [0.18947, 0.31482, 0.06121, 2.20876, -1.93737],
            [0.27112, 0.36976, 0.33219, 0.59606, -0.91878],
            [0.43019, 0.31374, 0.20877, 2.30225, -2.72846],
            [0.32442, 0.13646, 0.07802, 1.73329, -1.96559],
            [0.33774, 0.16566, 0.16597, 1.24659, -0.86389],
            [0.48632, 0.38714, 0.06888, 0.71858, -0.33140],
        ],
    )
    assert labels.tolist() == [0, 0, 0, 1, 0, 0, 1, 0]
    paths, path_labels = ex.path_examples(seg, demo.inp.scene, REF)
    assert np.argwhere(path_labels).tolist() == [[3, 2]]  # (4, 3)
    close(
        paths[3],
        [
            [0.65878, -3.04688, 0.00996, 0.13514],
            [0.35642, -1.64844, 0.02942, 0.13514],
            [0.15034, -0.69531, 0, 0],
            [0.18243, 0.84375, 0.00016, 0],
            [0.46115, -2.13281, 0, 0.13514],
            [0.28547, -1.32031, 0, 0.06419],
            [0.05236, 0.24219, 0, 0],
        ],
    )
    test = planner_time_paths(demo.inp.scene)
    close(test[3, :, 0], [0.51171, 0.27685, 0.11678, 0.14171, 0.3582, 0.22174, 0.04067])
    close(test[3, :, 3], [0.10497, 0.10497, 0, 0, 0.10497, 0.04986, 0])


def test_t012_forward_kinematics(t012):
    """§11.2 FK test: measured key configs as predictions, joints anchored at the hand."""
    demo, seg = t012
    scene = demo.inp.scene
    lengths = seg.lengths
    hands = [scene.gap_centres[3], scene.gap_centres[6], scene.target_c[:2]]
    expected = [
        {"neck": (0.1069, -0.5058), "shoulder": (0.2818, -0.5058), "elbow": (0.2960, -0.3315)},
        {"neck": (0.0300, -0.3425), "shoulder": (0.2048, -0.3425), "elbow": (0.1938, -0.1680)},
        {"neck": (-0.0270, -0.2116), "shoulder": (0.1478, -0.2116), "elbow": (0.1044, -0.0422)},
    ]
    old = {
        "neck": np.array([0.02199, -0.5909]),
        "shoulder": np.array([0.1726, -0.5909]),
        "elbow": np.array([0.1298, -0.4465]),
        "hand": scene.start,
    }
    occluders = ts.path_occluders(scene, walls_as_bl=False)  # 6 objects + 3 walls as C (Q24)
    sweeps = []
    for hand, kp, exp in zip(hands, seg.keypoints[1:], expected, strict=True):
        joints = arm.forward_kinematics(hand, kp.config, lengths)
        for name, xy in exp.items():
            close(joints[name], xy)
        sweeps.append((old, joints, np.ones(len(occluders), bool)))
        old = joints
    per_segment = [planner.arm_collision([s], occluders, REF) for s in sweeps]
    close(per_segment, [0.00437, 0, 0])
    assert planner.arm_collision(sweeps, occluders, REF) == pytest.approx(0.0043685, abs=1e-7)
    # FK with the per-sample link lengths reproduces the measured elbow and shoulder.
    inp = demo.inp
    for t in (0, 127, 165):
        per_sample = arm.ArmLengths(
            float(np.linalg.norm(inp.shoulder[t] - inp.elbow[t])),
            float(np.linalg.norm(inp.elbow[t] - inp.hand[t])),
        )
        config = arm.configuration(
            inp.hand[t], inp.elbow[t], inp.shoulder[t], arm.neck(inp.shoulder, inp.elbow)[t]
        )
        joints = arm.forward_kinematics(inp.hand[t], config, per_sample)
        close(joints["elbow"], inp.elbow[t], tol=1e-9)
        close(joints["shoulder"], inp.shoulder[t], tol=1e-9)


def test_t011_gap_then_object(sample_ingest):
    """§11.4: gap 3 (first inside at 125), then Med-1 picked (period (176, 260))."""
    demo = load_demo(sample_ingest, "sub_01", 11)
    seg = segment_trial(demo.inp, REF)
    assert seg.interaction == (0, 1)
    assert seg.keypoints[1].sample == 125 and seg.keypoints[1].element == "gap 3"
    assert seg.periods["FailOnTouchObstacleMed-1"] == (176, 260)
    _, labels = ex.path_examples(seg, demo.inp.scene, REF)
    assert np.argwhere(labels).tolist() == [[2, 5]]  # (3, 6)
    (d,) = ex.direction_examples(seg, demo.inp.scene, demo.final_positions, REF)
    close(d.free, [1, 1, 0.7, 0.66667, 1, 1, 1, 1])
    assert (d.hand_dir, d.target_dir, d.label) == ("FR", "FL", "RR")
    close(demo.final_positions["FailOnTouchObstacleMed-1"], [0.0979, 0.0431])


def test_t033_shows_the_transposed_path_label(full_ingest):
    """§11.3 (T033 is not in the sample): [1 0], bug Q19 and its fix."""
    demo = load_demo(full_ingest, "sub_01", 33)
    seg = segment_trial(demo.inp, REF)
    assert seg.interaction == (1, 0)
    assert seg.moved == ("FailOnTouchObstacleShort",)
    assert seg.periods["FailOnTouchObstacleShort"] == (158, 170)
    assert seg.gap_flags.tolist() == [0, 0, 1, 0, 0, 0, 1, 0]
    assert seg.labels_gap.tolist() == [0, 0, 0, 0, 0, 0, 1, 0]
    close(demo.inp.scene.gaps_bl[6, [0, 2]], [-0.1175, 0.0575 + 0.1175])
    _, labels = ex.path_examples(seg, demo.inp.scene, REF)
    assert np.argwhere(labels).tolist() == [[2, 6]]  # the code's (3, 7)
    _, fixed = ex.path_examples(seg, demo.inp.scene, quirks("corrected"))
    assert np.argwhere(fixed).tolist() == [[6, 2]]  # the intended (7, 3)
    (d,) = ex.direction_examples(seg, demo.inp.scene, demo.final_positions, REF)
    assert (d.label, d.hand_dir, d.target_dir) == ("FR", "FR", "FL")
    close(d.free, [1] * 8)
    close(demo.final_positions["FailOnTouchObstacleShort"], [0.1098, -0.0475])
