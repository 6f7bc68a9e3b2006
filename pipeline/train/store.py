"""Model files: skops (not pickle) with a JSON card beside each. The one owner of both."""

from __future__ import annotations

import json
from pathlib import Path

import numpy
import scipy
import sklearn
import skops
import skops.io as sio

from pipeline.errors import HlpError

# Types a model file may hold beyond skops' defaults; anything else refuses to load.
ALLOWED_TYPES = {
    "pipeline.train.learners.SubsetGPR",
    "sklearn.gaussian_process._gpr.GaussianProcessRegressor",
    "sklearn.gaussian_process.kernels.ConstantKernel",
    "sklearn.gaussian_process.kernels.Product",
    "sklearn.gaussian_process.kernels.RBF",
    "sklearn.gaussian_process.kernels.Sum",
    "sklearn.gaussian_process.kernels.WhiteKernel",
}


def versions() -> dict[str, str]:
    return {
        "scikit-learn": sklearn.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "skops": skops.__version__,
    }


def save(model, path: Path, card: dict) -> None:
    """Write `path` (.skops) and its card (`path` with .json)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    sio.dump(model, path)
    card = {**card, "versions": versions(), "file": path.name}
    path.with_suffix(".json").write_text(json.dumps(card, indent=2, default=float) + "\n")


def load(path: Path):
    """Load a .skops model, trusting only the types this project writes."""
    path = Path(path)
    if not path.exists():
        raise HlpError(f"model file {path} does not exist; run `hlp train` first")
    untrusted = sio.get_untrusted_types(file=path)
    unknown = sorted(set(untrusted) - ALLOWED_TYPES)
    if unknown:
        raise HlpError(f"{path}: refusing to load unexpected types {unknown}")
    return sio.load(path, trusted=untrusted)


def card(path: Path) -> dict:
    return json.loads(Path(path).with_suffix(".json").read_text())
