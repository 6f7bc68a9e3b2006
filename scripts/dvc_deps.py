"""The project files each DVC stage's command imports, transitively: `dvc.yaml`'s code deps.

    python scripts/dvc_deps.py           # print each stage's import closure
    python scripts/dvc_deps.py --write   # rewrite the code deps in dvc.yaml (data deps kept)

tests/test_dvc_deps.py checks dvc.yaml against the same closure, so a missed dependency (an
edit that `dvc repro` would not see) fails the tests.
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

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
            package = (
                ".".join(parts[:k]) if path.name == "__init__.py" else ".".join(parts[: k - 1])
            )
            todo += _imports(ast.parse(path.read_text()), package)
    return seen


def _handler_imports(command: str) -> set[str]:
    """The modules `hlp <command>` imports: cli.py's own and the module of the command's
    `main` (`pipeline/stages.py`)."""
    from pipeline.stages import BY_NAME

    tree = ast.parse((PACKAGE / "cli.py").read_text())
    top = {
        n.module
        for n in tree.body
        if isinstance(n, ast.ImportFrom) and n.module and n.module.startswith("pipeline")
    }
    return {*top, BY_NAME[command].main.split(":")[0]}


def stage_closure(command: str) -> set[Path]:
    """Project files `hlp <command>` executes."""
    return closure(_handler_imports(command), PACKAGE / "cli.py")


def deps(command: str) -> list[str]:
    """The closure as dvc.yaml deps: a folder where every .py file of it is needed."""
    rel = sorted(f.relative_to(REPO) for f in stage_closure(command))
    out, folders = [], {}
    for r in rel:
        if len(r.parts) > 2:
            folders.setdefault(r.parent, []).append(r)
        else:
            out.append(str(r))
    for folder, files in folders.items():
        every = sorted(p.relative_to(REPO) for p in (REPO / folder).glob("*.py"))
        out += [str(folder)] if sorted(files) == every else [str(f) for f in files]
    return sorted(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="rewrite dvc.yaml's code deps")
    args = ap.parse_args()
    path = REPO / "dvc.yaml"
    text = path.read_text()
    pipeline = yaml.safe_load(text)
    for name, spec in pipeline["stages"].items():
        code = deps(spec["cmd"].split()[1])
        print(f"{name}: {code}")
        spec["deps"] = [d for d in spec["deps"] if not str(d).startswith("pipeline")] + code
    if args.write:
        header = "".join(line + "\n" for line in text.splitlines() if line.startswith("#"))
        path.write_text(header + yaml.safe_dump(pipeline, sort_keys=False, width=200))


if __name__ == "__main__":
    main()
