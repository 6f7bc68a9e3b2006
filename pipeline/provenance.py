"""The versions that made a result: recorded in every report and model card.

Only what the lock pins (Python and the libraries the numbers depend on), nothing of the
machine or the checkout, so a report is the same bytes wherever the same lock made it.
"""

from __future__ import annotations

import platform
from importlib import metadata

PACKAGES = (
    "numpy",
    "scipy",
    "pandas",
    "pyarrow",
    "scikit-learn",
    "skops",
    "mujoco",
    "dm-control",
    "mcap",
    "rerun-sdk",
    "pydantic",
)


def versions() -> dict[str, str]:
    """{package: version} of Python and PACKAGES ('absent' for one not installed)."""
    found = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "absent"
    return found


def stamped(report: dict) -> dict:
    """`report` with the versions that made it (key `versions`)."""
    return {**report, "versions": versions()}


def footer() -> str:
    """A Markdown report's last line: the versions that made it."""
    return "\nMade with " + ", ".join(f"{k} {v}" for k, v in versions().items()) + ".\n"
