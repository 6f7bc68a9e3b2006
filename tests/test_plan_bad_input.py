"""`hlp plan` on bad scene and model files: exit status 2, one line naming the file and the
field, nothing on stdout; and property tests: any valid scene plans, any invalid one is
refused cleanly."""

from __future__ import annotations

import json
import shutil
import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.cli import main
from tests.helpers import GOOD_SCENE as GOOD


@pytest.fixture(scope="module")
def fold(sample_models):
    return sample_models / "reference" / "fold_0"


def _plan(tmp_path, capsys, scene, fold, *extra):
    path = tmp_path / "scene.json"
    if isinstance(scene, bytes):
        path.write_bytes(scene)
    elif isinstance(scene, str):
        path.write_text(scene)
    else:
        path.write_text(json.dumps(scene))
    code = main(["plan", str(path), "--models", str(fold), *extra])
    out, err = capsys.readouterr()
    return code, out, err


def _with(**changes):
    scene = json.loads(json.dumps(GOOD))
    for key, value in changes.items():
        scene[key] = value
    return scene


def _obstacle(k, **changes):
    scene = json.loads(json.dumps(GOOD))
    scene["obstacles"][k].update(changes)
    return scene


BAD = {
    "not utf-8": (b"\xff\xfe{", "not UTF-8"),
    "not json": ("{obstacles: }", "not JSON"),
    "a list": ("[1, 2]", "expected a JSON object"),
    "NaN coordinate": (
        json.dumps(GOOD).replace('"x": 0.2025', '"x": NaN'),
        "NaN is not a JSON number",
    ),
    "Infinity width": (json.dumps(GOOD).replace('"width": 0.1', '"width": Infinity'), "Infinity"),
    "null coordinate": (_obstacle(0, x=None), "obstacles[0].x"),
    "string coordinate": (_obstacle(1, z="-0.1"), "obstacles[1].z"),
    "negative width": (_obstacle(0, width=-0.1), "obstacles[0].width"),
    "zero depth": (_obstacle(2, depth=0), "obstacles[2].depth"),
    "off the table": (_obstacle(0, x=0.5), "obstacles[0] spans x"),
    "behind the table": (_obstacle(2, z=0.4), "obstacles[2] spans z"),
    "target off the table": (_with(target={"x": 0.9, "z": 0.1}), "target (0.9, 0.1)"),
    "no target": ({k: v for k, v in GOOD.items() if k != "target"}, "missing field 'target'"),
    "unknown key": (_with(colour="red"), "unknown field 'colour' (valid fields:"),
    "unknown obstacle key": (_obstacle(0, height=0.1), "unknown field 'obstacles[0].height'"),
    "table null": (_with(table=None), "table"),
    "table edges reversed": (_with(table={"left": 0.37, "right": -0.37}), "must be less than"),
    "arm length zero": (_with(arm={"l_se": 0}), "arm.l_se"),
    "arm length of a tower": (_with(arm={"l_eh": 30.0}), "arm.l_eh"),
    "huge coordinate": (_obstacle(0, x=1e308), "obstacles[0].x"),
    "huge table": (_with(table={"left": -1e308, "right": 0.37}), "table.left"),
    "huge row": (_with(rows=[-0.105, 1e308]), "rows"),
    "subnormal width": (_obstacle(0, width=1e-320), "obstacles[0].width"),
    "arm wrong type": (_with(arm={"shoulder": "left"}), "arm.shoulder"),
    "three rows given": (_with(rows=[-0.1, 0.0, 0.1]), "rows"),
    "three rows found": (
        {
            **{k: v for k, v in GOOD.items() if k != "rows"},
            "obstacles": [
                {"x": -0.2, "z": -0.2, "width": 0.1, "depth": 0.05},
                {"x": 0.0, "z": -0.05, "width": 0.1, "depth": 0.05},
                {"x": 0.2, "z": 0.1, "width": 0.1, "depth": 0.05},
            ],
        },
        "lie in 3 rows",
    ),
    "overlapping obstacles": (_obstacle(1, x=0.18), "overlap"),
    "repeated names": (_obstacle(1, name="Med"), "names repeat"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scene_files_exit_2_with_one_line(tmp_path, capsys, fold, case):
    scene, words = BAD[case]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # refused before any arithmetic could warn
        code, out, err = _plan(tmp_path, capsys, scene, fold)
    assert code == 2, (case, err)
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("hlp plan: ") and "scene.json" in err, err
    assert words in err, (case, err)


def test_a_folder_or_a_missing_file(tmp_path, capsys, fold):
    assert main(["plan", str(tmp_path), "--models", str(fold)]) == 2
    assert "is a folder" in capsys.readouterr().err
    assert main(["plan", str(tmp_path / "none.json"), "--models", str(fold)]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_zero_obstacles_with_rows_plans_through_gaps(tmp_path, capsys, fold):
    code, out, err = _plan(tmp_path, capsys, _with(obstacles=[]), fold)
    assert code == 0, err
    plan = json.loads(out)
    assert plan["decisions"] == ["gap", "gap"] and plan["keypoints"][-1]["label"] == "Target"


def test_a_good_scene_prints_strict_json(tmp_path, capsys, fold):
    code, out, err = _plan(tmp_path, capsys, GOOD, fold)
    assert code == 0, err
    json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in stdout"))


def _damaged(tmp_path, fold, name, how):
    bad = tmp_path / "fold"
    shutil.copytree(fold, bad)
    target = bad / name
    if how == "truncate":
        target.write_bytes(target.read_bytes()[:200])
    elif how == "text":
        target.write_text("not a zip")
    elif how == "swap":  # a file holding another learner (and its card)
        for ext in (".skops", ".json"):
            shutil.copy(fold / f"object{ext}", bad / f"gap{ext}")
    elif how == "swap_file":  # another learner's file under this learner's card
        shutil.copy(fold / "object.skops", target)
    elif how == "nocard":
        target.with_suffix(".json").unlink()
    return bad


@pytest.mark.parametrize(
    "name, how, words",
    [
        ("gap.skops", "truncate", "not those its card gap.json was written for"),
        ("path.skops", "text", "not those its card path.json was written for"),
        ("gap.skops", "swap_file", "not those its card gap.json was written for"),
        ("gap.skops", "swap", "holds the 'object' learner, expected 'gap'"),
        ("direction.skops", "nocard", "model card"),
    ],
)
def test_bad_model_files_exit_2(tmp_path, capsys, fold, name, how, words):
    bad = _damaged(tmp_path, fold, name, how)
    (tmp_path / "scene.json").write_text(json.dumps(GOOD))
    assert main(["plan", str(tmp_path / "scene.json"), "--models", str(bad)]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1, err


def test_a_model_of_another_mode_is_refused(tmp_path, capsys, sample_models):
    (tmp_path / "scene.json").write_text(json.dumps(GOOD))
    corrected = sample_models / "corrected" / "fold_0"
    args = ["plan", str(tmp_path / "scene.json"), "--models", str(corrected)]
    assert main([*args, "--mode", "reference"]) == 2
    assert "trained in 'corrected' mode, expected 'reference'" in capsys.readouterr().err
    assert main([*args, "--mode", "corrected"]) == 0


# ---- properties ------------------------------------------------------------------------------

HALF = 0.37


@st.composite
def valid_scenes(draw):
    """Two rows of 0-4 non-overlapping obstacles on the VR table, target and start on it."""
    obstacles = []
    rows = [-0.105, 0.055]
    for r, z in enumerate(rows):
        n = draw(st.integers(0, 4))
        widths = [draw(st.floats(0.03, 0.15)) for _ in range(n)]
        free = 2 * HALF - sum(widths) - 0.01 * (n + 1)
        if free < 0:
            widths, n, free = [], 0, 2 * HALF
        cuts = sorted(draw(st.floats(0, free)) for _ in range(n))
        x, last = -HALF + 0.01, 0.0
        for k, (w, c) in enumerate(zip(widths, cuts, strict=True)):
            x += c - last
            last = c
            obstacles.append(
                {"name": f"r{r}_{k}", "x": x + w / 2, "z": z, "width": w, "depth": 0.05}
            )
            x += w + 0.01
    return {
        "obstacles": obstacles,
        "target": {"x": draw(st.floats(-0.3, 0.3)), "z": draw(st.floats(0.12, 0.22))},
        "start": {"x": draw(st.floats(-0.3, 0.3)), "z": -0.25},
        "rows": rows,
    }


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(scene=valid_scenes())
def test_any_valid_scene_plans(tmp_path, capsys, fold, scene):
    code, out, err = _plan(tmp_path, capsys, scene, fold)
    assert code == 0, (scene, err)
    plan = json.loads(out)
    assert len(plan["decisions"]) == 2 and plan["keypoints"][-1]["label"] == "Target"


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    scene=valid_scenes(),
    field=st.sampled_from(["x", "z", "width", "depth"]),
    value=st.one_of(
        st.just(float("nan")),
        st.just(float("inf")),
        st.just(-1.0),
        st.just(5.0),
        st.text(max_size=3),
        st.none(),
        st.booleans(),
    ),
)
def test_any_invalid_obstacle_is_refused_cleanly(tmp_path, capsys, fold, scene, field, value):
    if not scene["obstacles"]:
        scene["obstacles"].append({"x": 0.0, "z": -0.105, "width": 0.05, "depth": 0.05})
    scene["obstacles"][0][field] = value
    text = json.dumps(scene)  # NaN and inf become NaN / Infinity tokens, refused too
    code, out, err = _plan(tmp_path, capsys, text, fold)
    assert code == 2 and out == "" and err.count("\n") == 1, (scene, err)
