"""dvc.yaml lists, for every stage, every project file its command imports (transitively),
so an edit to any of them makes `dvc repro` run the stage again instead of serving stale
results; and imports point down only."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("dvc_deps", REPO / "scripts" / "dvc_deps.py")
dvc_deps = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(dvc_deps)
PACKAGE = dvc_deps.PACKAGE
STAGES = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_every_imported_project_file_is_a_dependency(stage):
    spec = STAGES[stage]
    command = spec["cmd"].split()[1]
    deps = [REPO / d for d in spec["deps"] if not str(d).startswith(("$", ".."))]
    files = dvc_deps.stage_closure(command)
    missing = sorted(
        str(f.relative_to(REPO)) for f in files if not any(f == d or d in f.parents for d in deps)
    )
    assert not missing, (
        f"dvc.yaml stage '{stage}' misses deps {missing} (scripts/dvc_deps.py --write)"
    )


def test_hlp_plan_loads_no_ingest_mcap_or_rerun():
    files = dvc_deps.stage_closure("plan")
    files = {str(f.relative_to(PACKAGE)) for f in files}
    assert not {f for f in files if f.startswith("ingest/")}
    assert "mcap_io.py" not in files and "rerun_io.py" not in files


LAYERS = {  # a module may import its own layer or lower ones
    "core": 0,
    "foundation": 1,
    "stage": 2,
    "cli": 3,
}


FLOORS = ("learning", "plan")  # shared packages: the learners' recipe, the planning harness


def _layer(path: Path) -> int:
    rel = path.relative_to(PACKAGE)
    if rel.parts[0] == "core":
        return LAYERS["core"]
    if rel.name == "cli.py" and len(rel.parts) == 1:
        return LAYERS["cli"]
    if len(rel.parts) == 1 or rel.parts[0] in FLOORS:
        return LAYERS["foundation"]
    return LAYERS["stage"]


def test_imports_point_down_and_stages_do_not_import_each_other():
    problems = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        package = ".".join(("pipeline", *rel.parts[:-1]))
        for name in dvc_deps._imports(ast.parse(path.read_text()), package):
            target = dvc_deps._module_file(name)
            if target is None or target.name == "__init__.py":
                continue
            if _layer(target) > _layer(path):
                problems.append(f"{rel} imports {target.relative_to(PACKAGE)} (a higher layer)")
            trel = target.relative_to(PACKAGE)
            same_stage = len(rel.parts) > 1 and trel.parts[0] == rel.parts[0]
            if _layer(path) == _layer(target) == LAYERS["stage"] and not same_stage:
                problems.append(f"{rel} imports another stage's {trel}")
    assert not problems, problems


def test_every_input_folder_of_a_stage_command_is_a_dependency():
    """The inputs are declared once (`pipeline/stages.py`); dvc.yaml's deps must hold every
    input folder the stage's command names."""
    import shlex

    import yaml

    from pipeline.stages import BY_NAME

    stages = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
    missing = []
    for name, spec in stages.items():
        words = shlex.split(spec["cmd"])
        command = BY_NAME[words[1]]
        deps = [str(d) for d in spec.get("deps", [])]
        for arg in command.inputs():
            for flag in arg.flags:
                if flag in words:
                    value = words[words.index(flag) + 1].rstrip("/")
                    if not any(d == value or d.startswith(value + "/") for d in deps):
                        missing.append(f"{name}: {flag} {value}")
    assert not missing, missing
