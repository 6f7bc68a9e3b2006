"""`hlp check-mcap`: does an MCAP file read as Foxglove reads it?

Read with the `mcap` library's own reader (CRCs checked), then, as Foxglove's app would:
    - every schema is a published Foxglove schema (`foxglove.*`, encoding `jsonschema`, the
      text of `pipeline/foxglove_schemas/`), every channel's messages `json`;
    - every message (or every `every`-th of a channel, with its first and last) is valid
      against its schema (jsonschema, Draft 2020-12), and its `timestamp`s equal its log time;
    - log times never decrease on a channel;
    - the transforms form a tree: each frame has one parent, no cycles; the display frame
      Foxglove picks (base_link, odom, map or earth if present, else the root with the most
      descendants) reaches every frame an entity is drawn in, and a frame-locked entity's
      frame has a transform at or before the entity's time.
"""

from __future__ import annotations

import dataclasses
import json
import struct
import sys
from collections import defaultdict
from pathlib import Path

import jsonschema
import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader

from pipeline import mcap_io

PREFERRED_DISPLAY_FRAMES = ("base_link", "odom", "map", "earth")


@dataclasses.dataclass
class McapCheck:
    """What the check found in one file."""

    path: str
    messages: int = 0
    validated: int = 0
    channels: dict[str, str] = dataclasses.field(default_factory=dict)  # topic -> schema
    display_frame: str | None = None
    frames: list[str] = dataclasses.field(default_factory=list)
    problems: list[str] = dataclasses.field(default_factory=list)


def _stamps(schema: str, doc: dict) -> list[dict]:
    if schema == mcap_io.FRAME_TRANSFORMS:
        return [t["timestamp"] for t in doc.get("transforms", [])]
    if schema == mcap_io.SCENE_UPDATE:
        return [e["timestamp"] for e in doc.get("entities", [])]
    return [doc["timestamp"]] if "timestamp" in doc else []


def check_file(path: str | Path, every: int = 1) -> McapCheck:
    """Check one file; `every` thins the schema validation (1: every message). A file the
    `mcap` reader cannot read is a problem, not an exception."""
    out = McapCheck(str(path))
    try:
        _read(path, every, out)
    except (McapError, struct.error, zstandard.ZstdError, ValueError, KeyError) as exc:
        out.problems.append(f"cannot be read as MCAP: {type(exc).__name__}: {exc}")
    return out


def _read(path, every: int, out: McapCheck) -> None:
    problems = out.problems
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        validators, names = {}, {}
        for sid, s in summary.schemas.items():
            names[sid] = s.name
            if s.encoding != "jsonschema" or not s.name.startswith("foxglove."):
                problems.append(f"schema {s.name!r}: encoding {s.encoding!r}, not a Foxglove one")
                continue
            published = mcap_io.foxglove_schema(s.name)
            if json.loads(s.data) != published:
                problems.append(f"schema {s.name!r} differs from Foxglove's published schema")
            validators[sid] = jsonschema.Draft202012Validator(published)
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        for ch in summary.channels.values():
            out.channels[ch.topic] = names.get(ch.schema_id, "?")
            if ch.message_encoding != "json":
                problems.append(f"{ch.topic}: message encoding {ch.message_encoding!r}, not json")
        seen: dict[int, int] = defaultdict(int)
        last: dict[int, int] = {}
        parents: dict[str, str] = {}
        first_transform: dict[str, int] = {}
        entity_frames: list[tuple[str, bool, int, str]] = []
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            i = seen[channel.id]
            seen[channel.id] += 1
            out.messages += 1
            doc = json.loads(message.data)
            name = schema.name if schema else "?"
            where = f"{channel.topic} message {i}"
            if message.log_time < last.get(channel.id, 0):
                problems.append(f"{where}: log time {message.log_time} goes back")
            last[channel.id] = message.log_time
            validator = validators.get(channel.schema_id)
            if validator and (i % every == 0 or i == counts.get(channel.id, 0) - 1):
                out.validated += 1
                for error in validator.iter_errors(doc):
                    problems.append(f"{where}: {error.message} at {list(error.absolute_path)}")
            for st in _stamps(name, doc):
                if st.get("sec", 0) * 1_000_000_000 + st.get("nsec", 0) != message.log_time:
                    problems.append(f"{where}: timestamp {st} is not its log time")
            if name == mcap_io.FRAME_TRANSFORMS:
                for t in doc.get("transforms", []):
                    child, parent = t["child_frame_id"], t["parent_frame_id"]
                    if parents.setdefault(child, parent) != parent:
                        problems.append(f"{where}: {child} re-parented to {parent}")
                    first_transform.setdefault(child, message.log_time)
            elif name == mcap_io.SCENE_UPDATE:
                for e in doc.get("entities", []):
                    entity_frames.append(
                        (e["frame_id"], e.get("frame_locked", False), message.log_time, where)
                    )
    _check_tree(out, parents, first_transform, entity_frames)


def check_task(path: str, every: int) -> tuple[int, list[str]]:
    """One file's check as a parallel task: (messages, problems)."""
    result = check_file(path, every)
    return result.messages, result.problems


def _root(frame: str, parents: dict[str, str], problems: list[str]) -> str:
    path = [frame]
    while path[-1] in parents:
        path.append(parents[path[-1]])
        if path[-1] in path[:-1]:
            problems.append(f"transform cycle: {' -> '.join(path)}")
            break
    return path[-1]


def _check_tree(out: McapCheck, parents, first_transform, entity_frames) -> None:
    frames = set(parents) | set(parents.values()) | {f for f, *_ in entity_frames}
    out.frames = sorted(frames)
    if not frames:
        return
    roots = {f: _root(f, parents, out.problems) for f in frames}
    descendants: dict[str, int] = defaultdict(int)
    for f, r in roots.items():
        descendants[r] += f != r
    preferred = [f for f in PREFERRED_DISPLAY_FRAMES if f in frames]
    display = preferred[0] if preferred else max(descendants, key=descendants.get)
    out.display_frame = display
    for frame, locked, t, where in entity_frames:
        if roots[frame] != roots[display]:
            out.problems.append(f"{where}: frame {frame!r} has no transform path to {display!r}")
        elif locked and frame != roots[frame] and first_transform.get(frame, t + 1) > t:
            out.problems.append(f"{where}: frame {frame!r} has no transform at or before {t}")


def main(args) -> int:
    """`hlp` check-mcap: its options are declared in `pipeline/stages.py`."""
    from pathlib import Path

    from pipeline.errors import SourceError
    from pipeline.parallel import run_tasks

    files = []
    for path in map(Path, args.paths):
        if not path.exists():
            raise SourceError(f"{path} does not exist; expected an .mcap file or a folder of them")
        found = sorted(p for p in path.rglob("*.mcap") if p.is_file()) if path.is_dir() else [path]
        files += found
    if not files:
        raise SourceError(f"no .mcap files under {' '.join(args.paths)}")
    if args.every < 1 or args.full < 0 or args.workers < 1:
        raise SourceError(
            f"--every {args.every}, --full {args.full}, --workers {args.workers}: expected "
            "--every >= 1, --full >= 0 and --workers >= 1"
        )
    jobs = [(str(f), 1 if i < args.full else args.every) for i, f in enumerate(files)]
    bad = messages = 0
    for (path, _), (n, problems) in run_tasks(
        check_task, jobs, workers=args.workers, desc="check-mcap", unit="file", quiet=args.quiet
    ):
        messages += n
        bad += bool(problems)
        for problem in problems[:20]:
            print(f"{path}: {problem}")
    print(
        f"check-mcap: {len(files) - bad} of {len(files)} files ({messages} messages) read as "
        "Foxglove reads them" + (f"; {bad} with problems" if bad else ""),
        file=sys.stderr,
    )
    return 1 if bad else 0
