"""Reading params.yaml (one owner): a YAML file with no key given twice, its sections, the
defaults every model takes from the repository's params.yaml, and a command's overrides.

A params file that does not exist, is empty, is not valid YAML, gives a key twice or names a
section that does not exist is a ParamsError naming the file and the line.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import yaml

from pipeline.errors import ParamsError

SECTIONS = (
    "data", "ingest", "segment", "train", "select", "heldout", "curve", "evaluate", "deploy",
)  # fmt: skip

DEFAULTS = Path(__file__).resolve().parents[1] / "params.yaml"  # the one source of defaults


def defaults_at(path: tuple[str, ...]) -> dict[str, Any]:
    """The values under `path` (section, then nested keys) of the repository's params.yaml:
    every setting's default is written there, and only there."""
    try:
        stat = DEFAULTS.stat()
    except OSError:
        raise ParamsError(
            f"the defaults file {DEFAULTS} is missing: every setting's default lives there"
        ) from None
    values: Any = _load_file(DEFAULTS, stat.st_mtime_ns, stat.st_size)
    for key in path:
        values = (values or {}).get(key) or {}
    return dict(values)


def merged(defaults: dict[str, Any], given: dict[str, Any]) -> dict[str, Any]:
    """`given` over `defaults`, nested mappings merged key by key."""
    out = dict(defaults)
    for key, value in given.items():
        base = out.get(key)
        out[key] = (
            merged(base, value) if isinstance(base, dict) and isinstance(value, dict) else value
        )
    return out


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe YAML loader that refuses a key given twice in one mapping."""


def _construct_mapping(loader, node, deep=False):
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        line = key_node.start_mark.line + 1
        if key in seen:
            raise ParamsError(
                f"{loader.name}:{line}: key '{key}' given twice (first at line {seen[key]}); "
                "give each key once"
            )
        seen[key] = line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def parse_yaml(text: str, name: str) -> Any:
    """YAML from `text` (named `name` in messages); a duplicate key or a syntax error is one
    ParamsError line naming the file, the line and the problem."""
    loader = _UniqueKeyLoader(text)
    loader.name = name
    try:
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"{name}:{mark.line + 1}" if mark else name
        raise ParamsError(f"{where}: not valid YAML: {exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise ParamsError(f"{name}: not valid YAML: {exc}") from None
    finally:
        loader.dispose()


@functools.lru_cache(maxsize=32)
def _load_file(path: Path, mtime_ns: int, size: int) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamsError(f"params file {path} cannot be read: {exc}") from None
    data = parse_yaml(text, str(path))
    if data is None:
        raise ParamsError(f"{path}: the params file is empty; expected sections {list(SECTIONS)}")
    if not isinstance(data, dict):
        raise ParamsError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    unknown = sorted(str(k) for k in data if k not in SECTIONS)
    if unknown:
        raise ParamsError(f"{path}: unknown section(s) {unknown}; valid: {list(SECTIONS)}")
    for name, value in data.items():
        if value is not None and not isinstance(value, dict):
            raise ParamsError(
                f"{path}: section '{name}' must be a mapping of keys, got {type(value).__name__}"
            )
    return data


def load_section(path: str | Path, section: str) -> dict[str, Any]:
    """Read one section of a params.yaml file ({} when the file has no such section);
    ParamsError when the file does not exist, is empty, is not valid YAML, gives a key
    twice or names a section that does not exist."""
    path = Path(path)
    if path.is_dir():
        raise ParamsError(f"params file {path} is a directory, expected a YAML file")
    try:
        stat = path.stat()
    except FileNotFoundError:
        raise ParamsError(f"params file {path} does not exist (give --params FILE)") from None
    except OSError as exc:
        raise ParamsError(f"params file {path} cannot be read: {exc}") from None
    data = _load_file(path.resolve(), stat.st_mtime_ns, stat.st_size)
    return dict(data.get(section) or {})


def read(cls, path: str | Path, overrides: dict[str, Any] | None = None):
    """A stage's params from its section of `path`, with command-line `overrides`."""
    section = cls.section
    values = {**load_section(path, section), **{k: v for k, v in (overrides or {}).items()}}
    return cls.from_dict(values, source=str(path))


def overrides(args, *names: str) -> dict[str, Any]:
    """The command-line options `names` that were given (not None), as params overrides."""
    return {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}
