"""Model files: skops (not pickle) with a JSON card beside each. The one owner of both."""

from __future__ import annotations

import functools
import hashlib
import json
import zipfile
from collections.abc import Iterable
from pathlib import Path

import skops.io as sio

from pipeline import provenance
from pipeline.errors import HlpError

# Types a model file may hold beyond skops' defaults; anything else refuses to load.
ALLOWED_TYPES = {
    "pipeline.learning.gp.SubsetGPR",
    "sklearn.ensemble._hist_gradient_boosting.binning._BinMapper",
    "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor",
    "sklearn.gaussian_process.kernels.ConstantKernel",
    "sklearn.gaussian_process.kernels.Product",
    "sklearn.gaussian_process.kernels.RBF",
    "sklearn.gaussian_process.kernels.Sum",
    "sklearn.gaussian_process.kernels.WhiteKernel",
}


def sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes (hex)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def input_hashes(paths: Iterable[str | Path]) -> dict[str, str]:
    """{file name: SHA-256} of the input tables a model was trained from (its card's
    `inputs`)."""
    return {Path(p).name: sha256(p) for p in sorted(map(Path, paths))}


def save(model, path: Path, card: dict) -> None:
    """Write `path` (.skops) and its card (`path` with .json), byte-identical for identical
    models (`canonical`); the card records the file's SHA-256, checked on every load."""
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = path.with_name(f".{path.name}.raw")
    sio.dump(model, raw)
    canonical(raw, path)
    raw.unlink()
    card = {**card, "versions": provenance.versions(), "file": path.name, "sha256": sha256(path)}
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


def check_inputs(cards: dict[str, dict], folder: Path) -> None:
    """HlpError unless every input table the `cards` ({model file: card}) record is in
    `folder` with the bytes it was trained from (a segment rerun after training is caught)."""
    for model, c in cards.items():
        for name, digest in sorted(dict(c.get("inputs") or {}).items()):
            table = Path(folder) / name
            if not table.is_file():
                raise HlpError(f"{model}: trained from {table}, which does not exist")
            if _hash_of(table) != digest:
                raise HlpError(
                    f"{model}: trained from another {table} than the one here (the segment "
                    "tables changed after training); retrain with `hlp train` (dvc repro)"
                )


@functools.lru_cache(maxsize=256)
def _hash_cached(path: str, size: int, mtime_ns: int) -> str:
    return sha256(path)


def _hash_of(path: Path) -> str:
    st = path.stat()
    return _hash_cached(str(path.resolve()), st.st_size, st.st_mtime_ns)


# The train settings that shape the models (not how the fits are spread over CPUs).
TRAINED_WITH_EXCLUDES = {"workers", "backend", "ray_address"}


def check_trained_with(models_dir: Path, train) -> None:
    """HlpError unless `models_dir` (the train stage's folder) was trained with the train
    settings `train` (TrainParams) holds: Table I of models of another seed or fold count
    than params.yaml says is refused, not written."""
    path = Path(models_dir) / "report.json"
    try:
        recorded = json.loads(path.read_text(encoding="utf-8")).get("train")
    except FileNotFoundError:
        raise HlpError(f"{path} does not exist; run `hlp train` first") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError) as exc:
        raise HlpError(f"{path}: not the train stage's report ({exc})") from None
    if not isinstance(recorded, dict):
        raise HlpError(f"{path}: records no train settings; retrain with `hlp train`")
    given = train.model_dump(mode="json", exclude=TRAINED_WITH_EXCLUDES)
    differ = sorted(k for k in given.keys() | recorded.keys() if given.get(k) != recorded.get(k))
    if differ:
        said = ", ".join(f"{k} {recorded.get(k)!r}" for k in differ)
        now = ", ".join(f"{k} {given.get(k)!r}" for k in differ)
        raise HlpError(
            f"{models_dir} was trained with train {said}, but the params say {now}; "
            "retrain with `hlp train` (dvc repro), or give the params it was trained with"
        )


def check_card(
    path: Path,
    learner: str,
    features,
    mode: str | None = None,
    fold: int | None = None,
    unseen: Iterable[str] = (),
) -> dict:
    """The card of `path`, refused (HlpError) unless it holds `learner`, trained in `mode`
    and for `fold` (if given) on `features`, on none of the `unseen` participants (those
    the caller tests), and the file's bytes are the ones the card was written for."""
    path = Path(path)
    c = card(path)
    if c["learner"] != learner:
        raise HlpError(f"{path}: holds the {c['learner']!r} learner, expected {learner!r}")
    if mode is not None and c["mode"] != mode:
        raise HlpError(f"{path}: trained in {c['mode']!r} mode, expected {mode!r}")
    if list(c["features"]) != list(features):
        raise HlpError(f"{path}: trained on features {c['features']}, expected {list(features)}")
    if fold is not None and c.get("fold") != fold:
        raise HlpError(
            f"{path}: its card says fold {c.get('fold')}, but it sits where fold {fold}'s "
            "models belong (fold folders swapped or copied?); retrain with `hlp train`"
        )
    trained_on = c.get("training_participants")
    if not (isinstance(trained_on, list) and all(isinstance(p, str) for p in trained_on)):
        raise HlpError(
            f"{path.with_suffix('.json')}: the card does not list its training_participants, "
            "so it cannot be shown not to have seen the participants it is tested on; "
            "retrain with `hlp train`"
        )
    leaked = sorted(set(unseen) & set(trained_on))
    if leaked:
        raise HlpError(
            f"{path}: trained on {', '.join(leaked)}, whom this run tests; refusing a model "
            "that has seen its test participants"
        )
    if not isinstance(c.get("sha256"), str):
        raise HlpError(f"{path.with_suffix('.json')}: the card records no sha256 of its file; "
                       "retrain with `hlp train`")  # fmt: skip
    if path.is_file() and sha256(path) != c["sha256"]:
        raise HlpError(
            f"{path}: its bytes are not those its card {path.with_suffix('.json').name} was "
            "written for (replaced or damaged after training); retrain or restore the pair"
        )
    return c
