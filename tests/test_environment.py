"""One environment: requirements.lock pins every dependency of pyproject.toml, and the
installed packages are the lock's (the README's commands install with it as constraints)."""

from __future__ import annotations

import re
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~\[ ;]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def _lock() -> dict[str, str]:
    pins = {}
    for line in (REPO / "requirements.lock").read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.\-\[\]]+)==([^\s;]+)", line)
        if m:
            pins[_name(m.group(1))] = m.group(2)
    return pins


def test_the_lock_pins_every_dependency():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    wanted = [*project["dependencies"], *project["optional-dependencies"]["test"]]
    missing = sorted({_name(r) for r in wanted} - set(_lock()))
    assert not missing, f"requirements.lock lacks {missing}: run `bash scripts/lock.sh`"


def test_the_installed_packages_are_the_locks():
    differ = []
    for name, version in sorted(_lock().items()):
        try:
            installed = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue  # a platform-specific pin that this machine does not need
        if installed != version:
            differ.append(f"{name} {installed} (lock: {version})")
    if differ:
        pytest.fail(
            "installed packages differ from requirements.lock: "
            + ", ".join(differ)
            + '; install with `python3 -m pip install -c requirements.lock -e ".[test]"`'
        )
