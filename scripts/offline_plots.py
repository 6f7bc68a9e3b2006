"""Build `.dvc/plots/offline.html`: DVC's plots page with vega, vega-lite and vega-embed
inlined, so that `dvc plots show` draws with no network (DVC's own page loads them from a
CDN and is blank offline). `.dvc/config` names the template (`plots.html_template`).

The three libraries are the versions DVC's renderer names (dvc-render's vega.py), taken
from the npm registry's tarballs and checked against the registry's sha512 integrity:

    python3 scripts/offline_plots.py          # needs the npm registry once; writes the page
"""

from __future__ import annotations

import base64
import hashlib
import io
import sys
import tarfile
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / ".dvc" / "plots" / "offline.html"
PACKAGES = {  # name: (version, the registry's dist.integrity, sha512 in base64)
    "vega": (
        "5.20.2",
        "qmH7aD9GGPpssVdxL1xgcdxTbQzyRUeRR16Os385ymvQhiwCYQNA6+eXUPAZDTVLfk0RXu6Jzj6kUE5jQ80EVw==",
    ),
    "vega-lite": (
        "5.2.0",
        "Yxcg8MvYfxHcG6BbkaKT0oVCIMIcE19UvqIsEwBmyd/7h2nzW7oRnID81T8UrY7hpDrIr6wa2JADOT2dhGNErw==",
    ),
    "vega-embed": (
        "6.18.2",
        "wcDyQPE4J5aiCDc3/suH5RQDvrKkjuLkhzUcbOLwEkNF8/+pp17tS0JghzEvAPNRg+5aG1/N2ydixq8Lk3dOlg==",
    ),
}

PAGE = """<!DOCTYPE html>
<html>
<head>
    {{refresh_tag}}
    <meta charset="utf-8">
    <title>HLP pipeline: DVC plots</title>
{scripts}
    <style>
        table {{
            border-spacing: 15px;
        }}
    </style>
</head>
<body>
    {{plot_divs}}
</body>
</html>
"""


def library(name: str, version: str, integrity: str) -> str:
    """The minified build of an npm package, its tarball checked against `integrity`."""
    url = f"https://registry.npmjs.org/{name}/-/{name}-{version}.tgz"
    with urllib.request.urlopen(url, timeout=60) as response:
        data = response.read()
    digest = base64.b64encode(hashlib.sha512(data).digest()).decode()
    if digest != integrity:
        sys.exit(f"{url}: sha512 {digest}, expected {integrity}")
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        text = tar.extractfile(f"package/build/{name}.min.js").read().decode("utf-8")
    if "</script" in text.lower() or "{plot_divs}" in text:
        sys.exit(f"{name}: its build cannot be inlined in a script element")
    return text


def main() -> None:
    scripts = "\n".join(
        f"    <!-- {name} {version} (npm, sha512 {integrity[:16]}...) -->\n"
        f"    <script>{library(name, version, integrity)}</script>"
        for name, (version, integrity) in PACKAGES.items()
    )
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(PAGE.format(scripts=scripts), encoding="utf-8")
    print(f"{OUT.relative_to(REPO)}: {OUT.stat().st_size:,} bytes")


if __name__ == "__main__":
    main()
