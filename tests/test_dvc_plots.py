"""`dvc plots show` draws offline and every plot names fields its data has: the templates
exist, the page inlines its libraries (no CDN), and each plot's x and y are columns of the
committed CSV it reads."""

from __future__ import annotations

import configparser
import csv
import re
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
BUILTIN = {"linear", "simple", "scatter", "smooth", "confusion", "confusion_normalized",
           "bar_horizontal", "bar_horizontal_sorted"}  # fmt: skip


def _plots() -> list[tuple[str, dict]]:
    """(csv file, its plot's properties) of every stage-level plot in dvc.yaml."""
    stages = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
    out = []
    for stage in stages.values():
        for entry in stage.get("plots", []):
            ((path, props),) = entry.items()
            out.append((path, props or {}))
    return out


def test_the_page_draws_offline():
    config = configparser.ConfigParser()
    config.read(REPO / ".dvc" / "config")
    page = REPO / ".dvc" / config["plots"]["html_template"]
    html = page.read_text(encoding="utf-8")
    assert "{plot_divs}" in html and "{scripts}" not in html  # DVC's CDN tags have no place
    assert not re.search(r"<script[^>]+src=", html), "a script loaded from elsewhere"
    for library in ("vega 5.20.2", "vega-lite 5.2.0", "vega-embed 6.18.2"):
        assert f"<!-- {library} (npm" in html


def test_every_plot_names_columns_of_its_data():
    for path, props in _plots():
        template = props.get("template", "linear")
        assert template in BUILTIN or (REPO / ".dvc" / "plots" / f"{template}.json").is_file()
        if not path.endswith(".csv") or not (REPO / path).is_file():
            continue
        with open(REPO / path, newline="") as handle:
            header = next(csv.reader(handle))
        for axis in ("x", "y"):
            if axis in props:
                assert props[axis] in header, (path, axis, props[axis], header)
        if template.endswith("_by_mode"):
            assert "mode" in header, path
