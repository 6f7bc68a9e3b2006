"""Training pieces: split invariants, balancing weights, model selection, save and load."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline import store
from pipeline.learning import learners as L
from pipeline.learning import sampling
from pipeline.splits import fold_participants, make_splits

PEOPLE = [
    f"sub_{i:02d}"
    for i in (
        1,
        2,
        3,
        4,
        6,
        7,
        8,
        9,
        11,
        12,
        13,
        14,
        15,
        16,
        17,
        18,
        19,
        20,
        21,
        22,
        23,
        24,
        25,
        26,
    )
]


@pytest.mark.parametrize("protocol", ["paper", "groupkfold"])
def test_split_invariants(protocol):
    splits = make_splits(PEOPLE, protocol, 5, 19, np.random.default_rng(1))
    tests = []
    for k in range(5):
        train, test = fold_participants(splits, k, "train"), fold_participants(splits, k, "test")
        assert not set(train) & set(test)
        assert sorted(train + test) == PEOPLE
        tests.append(frozenset(test))
    if protocol == "paper":
        assert all(len(t) == 5 for t in tests) and len(set(tests)) == 5
    else:  # disjoint, covering everyone once
        assert sorted(p for t in tests for p in t) == PEOPLE


def test_splits_are_seeded():
    a = make_splits(PEOPLE, "paper", 5, 19, np.random.default_rng(1))
    b = make_splits(PEOPLE, "paper", 5, 19, np.random.default_rng(1))
    c = make_splits(PEOPLE, "paper", 5, 19, np.random.default_rng(2))
    assert a.equals(b) and not a.equals(c)


def test_oversampling_balances_with_floor_copies_plus_a_random_remainder():
    y = np.array([0] * 10 + [1] * 3)
    counts = sampling.oversample_counts(y, np.random.default_rng(0))
    assert counts[y == 0].tolist() == [1] * 10
    assert counts[y == 1].sum() == 10 and set(counts[y == 1].tolist()) == {3, 4}


def test_leaky_split_keeps_copies_on_both_sides_and_clean_split_does_not():
    y = np.array([0] * 100 + [1] * 10)
    rng = np.random.default_rng(0)
    w_train, w_val = sampling.mc_split(y, sampling.oversample_counts(y, rng), rng)
    assert w_train.sum() == 160 and w_val.sum() == 40  # 80/20 of the 200 balanced entries
    assert ((w_train > 0) & (w_val > 0))[y == 1].any()  # duplicates straddle (Q26)
    w_train, w_val = sampling.clean_split(y, rng)
    assert not ((w_train > 0) & (w_val > 0)).any()
    assert w_train[y == 1].sum() == w_train[y == 0].sum() == 80


def test_subsample_keeps_the_class_balance():
    y = np.array([0] * 1000 + [1] * 50)
    w = sampling.oversample_counts(y, np.random.default_rng(0)).astype(float)
    capped = sampling.subsample(w, y, 400, np.random.default_rng(0))
    assert capped.sum() == 400 and capped[y == 1].sum() == capped[y == 0].sum() == 200


def test_an_arm_cap_trains_on_part_of_the_same_80_percent():
    y = np.arange(1000.0)
    full = L.draw_splits("arm", y, np.random.default_rng(3), False, 3)
    capped = L.draw_splits("arm", y, np.random.default_rng(3), False, 3, max_rows=300)
    for f, c in zip(full, capped, strict=True):
        assert f.w_train.sum() == 800 and c.w_train.sum() == 300
        assert (c.w_train <= f.w_train).all()  # a part of the uncapped split's training rows
        assert np.array_equal(c.w_val, f.w_val) and f.seed == c.seed  # the same validation
        assert not (f.w_train * f.w_val).any()


def test_best_model_selection():
    # Intersection of the top 3 by total, positive, negative accuracy.
    assert (
        L.select_best(
            [0.9, 0.8, 0.7, 0.6, 0.5], [0.9, 0.8, 0.7, 0.6, 0.5], [0.9, 0.8, 0.7, 0.6, 0.5]
        )
        == 0
    )
    assert (
        L.select_best(
            [0.9, 0.8, 0.85, 0.6, 0.5], [0.1, 0.8, 0.7, 0.9, 0.95], [0.1, 0.8, 0.7, 0.9, 0.95]
        )
        == 1
    )
    assert (
        L.select_best(
            [0.9, 0.8, 0.85, 0.6, 0.5], [0.1, 0.2, 0.3, 0.9, 0.95], [0.9, 0.8, 0.7, 0.1, 0.2]
        )
        == 2
    )
    # Empty intersection ({0,1,2} by total, {2,3,4} by positive, {0,1,3} by negative): best total.
    assert (
        L.select_best(
            [0.9, 0.8, 0.7, 0.1, 0.2], [0.1, 0.2, 0.7, 0.8, 0.9], [0.9, 0.8, 0.1, 0.7, 0.2]
        )
        == 0
    )


def test_weights_equal_duplicated_rows():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(60, 2))
    y = (x[:, 0] + 0.3 * rng.normal(size=60) > 0).astype(int)
    w = rng.integers(1, 4, 60).astype(float)
    weighted = L.fit_weighted(L.binary_svm(), x, y, w)
    dup = L.binary_svm().fit(np.repeat(x, w.astype(int), axis=0), np.repeat(y, w.astype(int)))
    grid = rng.normal(size=(200, 2))
    # The same optimum, up to the solver's stopping tolerance (1e-3 on the dual gradient).
    np.testing.assert_allclose(
        weighted.decision_function(grid), dup.decision_function(grid), atol=2e-3
    )
    assert (weighted.predict(grid) == dup.predict(grid)).mean() > 0.99


def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(80, 3))
    y = (x[:, 0] > 0).astype(int)
    svm = L.binary_svm().fit(x, y)
    gp = L.SubsetGPR(active_set=40, random_state=0).fit(
        x, np.sin(x[:, 1]) + 0.05 * rng.normal(size=80)
    )
    for name, model in (("svm", svm), ("gp", gp)):
        path = tmp_path / f"{name}.skops"
        store.save(model, path, {"learner": name, "mode": "reference", "features": ["a", "b", "c"]})
        loaded = store.load(path)
        np.testing.assert_array_equal(loaded.predict(x), model.predict(x))
        card = store.card(path)
        assert card["learner"] == name and "scikit-learn" in card["versions"]


def test_gp_prediction_is_sklearns_posterior_mean():
    from sklearn.gaussian_process import GaussianProcessRegressor

    rng = np.random.default_rng(0)
    x = rng.normal(size=(300, 4))
    y = np.sin(x[:, 0]) + 0.1 * rng.normal(size=300)
    model = L.SubsetGPR(active_set=100, random_state=0).fit(x, y)
    reference = GaussianProcessRegressor(model.kernel_, optimizer=None).fit(x, y - model.offset_)
    grid = rng.normal(size=(50, 4))
    np.testing.assert_allclose(
        model.predict(grid), reference.predict(grid) + model.offset_, atol=1e-10
    )
    assert np.sqrt(np.mean((model.predict(x) - y) ** 2)) < 0.2


def test_two_trainings_give_byte_identical_model_files(sample_segment, sample_models, tmp_path):
    """Identical inputs, identical files, however the fits are run (here on a local Ray
    instead of the process pool): DVC sees no change, downstream hashes hold."""
    from conftest import SMALL_TRAIN

    from pipeline.params import MODES, TrainParams
    from pipeline.train.run import run

    again = tmp_path / "models"
    run(TrainParams(**{**SMALL_TRAIN, "backend": "ray"}), sample_segment, again, MODES, quiet=True)
    first = sorted(p.relative_to(sample_models) for p in sample_models.rglob("*") if p.is_file())
    second = sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    assert first == second
    differ = [str(p) for p in first if (sample_models / p).read_bytes() != (again / p).read_bytes()]
    assert not differ, differ


def test_a_lone_split_unvalidated_gives_the_same_models(sample_segment, tmp_path):
    """The select stage's inner learners (one split) skip scoring their validation rows:
    the same model files; only the cards say they were not validated."""
    from conftest import SMALL_TRAIN

    from pipeline.learning.fold import train_fold
    from pipeline.params import TrainParams

    params = TrainParams(**{**SMALL_TRAIN, "mc_splits": 1})
    people = ["sub_01", "sub_02", "sub_03", "sub_04"]
    for validate in (True, False):
        train_fold(sample_segment, tmp_path / str(validate), "corrected", 1000, people, params,
                   validate=validate)  # fmt: skip
    folder = {v: tmp_path / str(v) / "corrected" / "fold_1000" for v in (True, False)}
    models = sorted(p.name for p in folder[True].glob("*.skops"))
    assert len(models) == len(L.MODELS)
    for name in models:
        assert (folder[True] / name).read_bytes() == (folder[False] / name).read_bytes(), name
    card = json.loads((folder[False] / "path.json").read_text())
    assert card["validation"] == [L.NOT_VALIDATED] and card["chosen_split"] == 0
    assert "total" in json.loads((folder[True] / "path.json").read_text())["validation"][0]


def test_merged_duplicates_train_the_same_svm():
    """Repeated (features, label) rows merged into one weighted row: the same decision
    function as the rows kept apart, on far fewer rows."""
    rng = np.random.default_rng(5)
    base = rng.integers(0, 4, size=(40, 2)).astype(float)  # a few distinct points, repeated
    x = base[rng.integers(0, 40, 300)]
    y = (x[:, 0] + rng.normal(0, 1.0, 300) > 1.5).astype(int)  # some points carry both labels
    w = rng.integers(0, 3, 300).astype(float)
    mx, my, mw = L.merge_duplicates(x, y, w)
    kept = np.unique(np.column_stack([x[w > 0], y[w > 0]]), axis=0)
    assert len(mx) == len(kept) < (w > 0).sum() and mw.sum() == w.sum()
    assert len(np.unique(mx, axis=0)) < len(mx)  # a point with both labels stays twice
    np.testing.assert_array_equal(np.column_stack([mx, my]), kept)
    merged = L.fit_weighted(L.binary_svm(), x, y, w)
    apart = L.binary_svm().fit(
        x[w > 0], y[w > 0], scaler__sample_weight=w[w > 0], svc__sample_weight=w[w > 0]
    )
    grid = rng.uniform(-1, 4, size=(200, 2))
    np.testing.assert_allclose(
        merged.decision_function(grid), apart.decision_function(grid), atol=2e-3
    )


def test_predicting_distinct_rows_gives_every_rows_answer():
    """A validation split predicted one distinct row at a time, answers copied to repeats:
    the answers of predicting every row, for the binary and the direction learners."""
    rng = np.random.default_rng(7)
    base = rng.normal(size=(30, 3))
    x = base[rng.integers(0, 30, 400)]
    y = (x[:, 0] + 0.3 * rng.normal(size=400) > 0).astype(int)
    w = np.ones(400)
    labels = np.array(list("ABC"))[rng.integers(0, 3, 400)]
    for model, target in (
        (L.fit_weighted(L.binary_svm(), x, y, w), y),
        (
            L.fit_weighted(L.SVC(kernel="linear", decision_function_shape="ovo"), x, labels, w),
            labels,
        ),
    ):
        query = x[rng.permutation(400)]
        distinct = L.predict_distinct(model, query)
        np.testing.assert_array_equal(distinct, model.predict(query))
        assert distinct.dtype == target.dtype and len(np.unique(query, axis=0)) < len(query)


def test_an_arm_row_asked_again_gets_the_same_numbers(sample_models):
    """Ra's answers kept per row: a repeated row, in the same call or a later one, gets
    exactly what a one-row prediction of a fresh model gives."""
    from pipeline.models import TrainedModels

    folder = sample_models / "corrected" / "fold_0"
    kept, fresh = TrainedModels(folder), TrainedModels(folder)
    rng = np.random.default_rng(3)
    configs, dists = rng.uniform(0, 1.5, (6, 2)), rng.uniform(-0.3, 0.3, (6, 2))
    blocks = [L.DIRECTIONS[i] for i in rng.integers(0, len(L.DIRECTIONS), 6)]
    pick = [0, 1, 0, 2, 1, 0]  # repeats within one call
    first = kept.arm_batch(configs[pick], dists[pick], [blocks[i] for i in pick])
    again = kept.arm_batch(configs, dists, blocks)
    expected = np.array(
        [fresh.arm(c, d, b) for c, d, b in zip(configs, dists, blocks, strict=True)]
    )
    assert np.array_equal(first, expected[pick]) and np.array_equal(again, expected)
    assert len(kept._arms) == 6
