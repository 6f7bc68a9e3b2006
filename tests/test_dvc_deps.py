"""dvc.yaml lists, for every stage, every project file its command imports (transitively),
so an edit to any of them makes `dvc repro` run the stage again instead of serving stale
results; and imports point down only."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "pipeline"


def _module_file(name: str) -> Path | None:
    """The file of a `pipeline...` module (a package's __init__.py), None if not ours."""
    if name != "pipeline" and not name.startswith("pipeline."):
        return None
    path = REPO / Path(*name.split("."))
    if path.is_dir():
        return path / "__init__.py"
    return path.with_suffix(".py") if path.with_suffix(".py").exists() else None


def _imports(tree: ast.AST, package: str) -> set[str]:
    """Every module an AST imports, at any depth (lazy imports in functions included)."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
                base = f"{base}.{node.module}" if node.module else base
            names.add(base)
            names |= {f"{base}.{a.name}" for a in node.names}  # `from pkg import module`
    return names


def closure(start: set[str], entry: Path | None = None) -> set[Path]:
    """Project files executed when the modules `start` are imported (`entry`, a file whose
    own imports are given in `start`, is counted but not scanned)."""
    seen: set[Path] = {entry} if entry else set()
    todo = list(start)
    while todo:
        name = todo.pop()
        parts = name.split(".")
        for k in range(1, len(parts) + 1):  # importing a.b.c runs a, a.b, a.b.c
            path = _module_file(".".join(parts[:k]))
            if path is None or path in seen:
                continue
            seen.add(path)
            package = ".".join(parts[:k]) if path.name == "__init__.py" else ".".join(parts[: k - 1])
            todo += _imports(ast.parse(path.read_text()), package)
    return seen


def _handler_imports(command: str) -> set[str]:
    """The modules `hlp <command>` imports: cli.py's own and its handler's lazy imports."""
    tree = ast.parse((PACKAGE / "cli.py").read_text())
    top = {
        n.module
        for n in tree.body
        if isinstance(n, ast.ImportFrom) and n.module and n.module.startswith("pipeline")
    }
    handler = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == f"_{command}")
    return {*top, *_imports(handler, "pipeline")}


STAGES = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_every_imported_project_file_is_a_dependency(stage):
    spec = STAGES[stage]
    command = spec["cmd"].split()[1]
    deps = [REPO / d for d in spec["deps"] if not str(d).startswith(("$", ".."))]
    files = closure(_handler_imports(command), PACKAGE / "cli.py")
    missing = sorted(
        str(f.relative_to(REPO))
        for f in files
        if not any(f == d or d in f.parents for d in deps)
    )
    assert not missing, f"dvc.yaml stage '{stage}' misses deps {missing}"


def test_hlp_plan_loads_no_ingest_mcap_or_rerun():
    files = closure(_handler_imports("plan"), PACKAGE / "cli.py")
    files = {str(f.relative_to(PACKAGE)) for f in files}
    assert not {f for f in files if f.startswith("ingest/")}
    assert "mcap_io.py" not in files and "rerun_io.py" not in files


LAYERS = {  # a module may import its own layer or lower ones
    "core": 0,
    "foundation": 1,
    "stage": 2,
    "cli": 3,
}


def _layer(path: Path) -> int:
    rel = path.relative_to(PACKAGE)
    if rel.parts[0] == "core":
        return LAYERS["core"]
    if rel.name == "cli.py" and len(rel.parts) == 1:
        return LAYERS["cli"]
    if len(rel.parts) == 1:
        return LAYERS["foundation"]
    return LAYERS["stage"]


def test_imports_point_down_and_stages_do_not_import_each_other():
    problems = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        package = ".".join(("pipeline", *rel.parts[:-1]))
        for name in _imports(ast.parse(path.read_text()), package):
            target = _module_file(name)
            if target is None or target.name == "__init__.py":
                continue
            if _layer(target) > _layer(path):
                problems.append(f"{rel} imports {target.relative_to(PACKAGE)} (a higher layer)")
            trel = target.relative_to(PACKAGE)
            same_stage = len(rel.parts) > 1 and trel.parts[0] == rel.parts[0]
            if _layer(path) == _layer(target) == LAYERS["stage"] and not same_stage:
                if trel.name == "run.py":
                    problems.append(f"{rel} imports another stage's driver {trel}")
    assert not problems, problems
