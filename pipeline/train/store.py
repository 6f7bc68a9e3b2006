"""Model files: skops (not pickle) with a JSON card beside each. The one owner of both."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy
import scipy
import sklearn
import skops
import skops.io as sio

from pipeline.errors import HlpError

# Types a model file may hold beyond skops' defaults; anything else refuses to load.
ALLOWED_TYPES = {
    "pipeline.train.gp.SubsetGPR",
    "sklearn.ensemble._hist_gradient_boosting.binning._BinMapper",
    "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor",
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
    """Write `path` (.skops) and its card (`path` with .json), byte-identical for identical
    models (`canonical`)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = path.with_name(f".{path.name}.raw")
    sio.dump(model, raw)
    canonical(raw, path)
    raw.unlink()
    card = {**card, "versions": versions(), "file": path.name}
    path.with_suffix(".json").write_text(json.dumps(card, indent=2, default=float) + "\n")


def canonical(src: Path, dest: Path) -> None:
    """Rewrite a skops zip without what changes from run to run: its members' write times
    (all 1980-01-01) and the object ids skops names nodes and array files by (renumbered in
    the order they first appear in schema.json). skops loads the result as it does the
    original: the ids only have to be consistent within a file."""
    numbers: dict[int, int] = {}

    def renumber(n: int) -> int:
        return numbers.setdefault(n, len(numbers) + 1)

    def walk(node):
        if isinstance(node, dict):
            out = {}
            for k, v in node.items():
                if k == "__id__" and isinstance(v, int):
                    out[k] = renumber(v)
                elif k == "file" and isinstance(v, str) and v.removesuffix(".npy").isdigit():
                    out[k] = f"{renumber(int(v.removesuffix('.npy')))}.npy"
                else:
                    out[k] = walk(v)
            return out
        if isinstance(node, list):
            return [walk(v) for v in node]
        return node

    with zipfile.ZipFile(src) as zin:
        schema = walk(json.loads(zin.read("schema.json")))
        members = {"schema.json": json.dumps(schema, indent=2).encode()}
        for info in zin.infolist():
            name = info.filename
            if name != "schema.json" and name.removesuffix(".npy").isdigit():
                name = f"{renumber(int(name.removesuffix('.npy')))}.npy"
            if info.filename != "schema.json":
                members[name] = zin.read(info)
    with zipfile.ZipFile(dest, "w") as zout:
        for name in sorted(members):
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zout.writestr(info, members[name])


def load(path: Path):
    """Load a .skops model, trusting only the types this project writes; HlpError for a
    missing, truncated or foreign file."""
    path = Path(path)
    if not path.is_file():
        raise HlpError(f"model file {path} does not exist; run `hlp train` first")
    try:
        untrusted = sio.get_untrusted_types(file=path)
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError, OSError) as exc:
        raise HlpError(f"{path}: not a readable skops model file ({exc})") from None
    unknown = sorted(set(untrusted) - ALLOWED_TYPES)
    if unknown:
        raise HlpError(f"{path}: refusing to load unexpected types {unknown}")
    try:
        return sio.load(path, trusted=untrusted)
    except Exception as exc:  # skops raises many types on a damaged file; name the file
        raise HlpError(
            f"{path}: the model cannot be loaded ({type(exc).__name__}: {exc})"
        ) from None


def card(path: Path) -> dict:
    """The JSON card beside a model file; HlpError if it is missing or not a card."""
    path = Path(path).with_suffix(".json")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise HlpError(f"model card {path} does not exist; run `hlp train` first") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise HlpError(f"{path}: not a readable model card ({exc})") from None
    if not isinstance(data, dict) or not {"learner", "mode", "features"} <= set(data):
        raise HlpError(f"{path}: not a model card (needs learner, mode and features)")
    return data


def check_card(path: Path, learner: str, features, mode: str | None = None) -> dict:
    """The card of `path`, refused (HlpError) unless it holds `learner`, trained in `mode`
    (if given) on `features`."""
    c = card(path)
    if c["learner"] != learner:
        raise HlpError(f"{path}: holds the {c['learner']!r} learner, expected {learner!r}")
    if mode is not None and c["mode"] != mode:
        raise HlpError(f"{path}: trained in {c['mode']!r} mode, expected {mode!r}")
    if list(c["features"]) != list(features):
        raise HlpError(f"{path}: trained on features {c['features']}, expected {list(features)}")
    return c
