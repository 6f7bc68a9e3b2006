"""The segmented demos as the planning harness plans and scores them (`TestDemo`): the
scene (mirrored for a left-hander where the mode mirrors), the person's choices and moved
obstacles, and a key that finds the same layout in other people's demos."""

from __future__ import annotations

import dataclasses
import functools
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow.compute as pc

from pipeline import schemas, tables
from pipeline.core import arm, metric
from pipeline.core import layout_segmentation as ls
from pipeline.core import rows as rw
from pipeline.core.modes import quirks
from pipeline.dataset import BLOCK_NAMES
from pipeline.demos import demo_trials, participant_layout_demos
from pipeline.segmented import human_of, segmented_demos, start_state

Choices = tuple[tuple[str, int], ...]  # per row (gap | object, index)


@dataclasses.dataclass(frozen=True)
class TestDemo:
    """A segmented demo as the evaluation plans and scores it.

    Attributes:
        scene: a two-row `taskspace.Scene` or a `layout.Layout` (mirrored for a left-hander
            where the mode mirrors).
        choices: per row what the person did; moved: every obstacle the person moved.
        scene_key: the layout as placed (mirroring undone, mm), to find the same scene in
            other participants' demos.
        human, configs, interaction: two-row modes only: the reference metric's flags, the
            person's keypoint configurations (rad), the interaction flags.
    """

    participant: str
    trial: int
    block: str
    mirrored: bool
    scene: object
    lengths: arm.ArmLengths
    config: np.ndarray
    joints: dict
    choices: Choices
    moved: frozenset[int]
    scene_key: tuple
    human: metric.Human | None = None
    configs: np.ndarray | None = None
    interaction: str | None = None


def scene_key(scene, mirrored: bool) -> tuple:
    """The layout as placed, mirroring undone, to the millimetre."""
    sign = -1.0 if mirrored else 1.0
    target = scene.target_c[:2] if hasattr(scene, "target_c") else scene.target

    def mm(xy):
        return (round(sign * float(xy[0]) * 1000), round(float(xy[1]) * 1000))

    obstacles = sorted((n, *mm(c[:2])) for n, c in zip(scene.names, scene.obstacles_c, strict=True))
    return (tuple(obstacles), mm(target), mm(scene.start))


def unmirror(scene, choices: Choices, mirrored: bool) -> Choices:
    """Choices with gap indices as in the unmirrored scene (gaps run the other way along a
    mirrored row); obstacles keep their index. Its own inverse."""
    if not mirrored:
        return choices
    model = rw.row_model(scene, quirks("corrected"))
    out = []
    for r, (kind, index) in enumerate(choices):
        if kind == "gap":
            gaps = rw.row_elements(model, r)[0]
            index = int(gaps[len(gaps) - 1 - int(np.flatnonzero(gaps == index)[0])])
        out.append((kind, index))
    return tuple(out)


def _test_demo(participant: str, demo, block: str, mirrored: bool, start, choices, moved,
               **two_row) -> TestDemo:  # fmt: skip
    """A demo of either model as the harness plans it: `start` is (lengths, config, joints);
    `two_row` the two-row modes' extra facts (human, configs, interaction)."""
    lengths, config, joints = start
    scene = demo.inp.scene
    return TestDemo(
        participant=participant,
        trial=demo.trial,
        block=block,
        mirrored=mirrored,
        scene=scene,
        lengths=lengths,
        config=config,
        joints=joints,
        choices=tuple(choices),
        moved=frozenset(moved),
        scene_key=scene_key(scene, mirrored),
        **two_row,
    )


def _two_row_demos(ingest_dir, seg_dir, mode: str, participant: str):
    keypoints = tables.read(
        Path(seg_dir) / mode / "keypoints.parquet",
        schemas.KEYPOINTS,
        filters=[("participant", "=", participant)],
    ).to_pylist()
    configs = defaultdict(list)
    for k in keypoints:
        if k["k"] > 0:
            configs[k["trial"]].append([k["theta_sh"], k["theta_el"]])
    for demo, row in segmented_demos(ingest_dir, seg_dir, mode, participant):
        human = human_of(row, demo.inp.scene)
        yield _test_demo(
            participant,
            demo,
            "structured",
            bool(quirks(mode).mirror_left_handed and demo.handedness == "left"),
            start_state(demo.inp, row),
            zip(human.decisions, human.elements, strict=True),
            (int(i) for i in np.flatnonzero(human.object_flags)),
            human=human,
            configs=np.array(configs[demo.trial]).reshape(-1, 2),
            interaction=row["interaction"],
        )


def _layout_demos(ingest_dir, seg_dir, mode: str, participant: str):
    demos = tables.read(
        Path(seg_dir) / mode / "demos.parquet",
        schemas.LAYOUT_DEMOS,
        filters=[("participant", "=", participant)],
    )
    mine = set(demos.filter(pc.equal(demos["status"], "segmented"))["trial"].to_pylist())
    trials = demo_trials(Path(ingest_dir), BLOCK_NAMES)
    rows = [
        r
        for r in trials.filter(pc.equal(trials["participant"], participant)).to_pylist()
        if r["trial"] in mine
    ]
    mirror = quirks(mode).mirror_left_handed
    for demo in participant_layout_demos(Path(ingest_dir), participant, rows, mirror):
        if demo.inp is None:
            continue
        seg = ls.segment(demo.inp)
        start = arm.start_state(
            demo.inp.hand[0], demo.inp.shoulder[0], demo.inp.elbow[0], seg.lengths
        )
        yield _test_demo(
            participant,
            demo,
            demo.block,
            bool(mirror and demo.handedness == "left"),
            start,
            zip(seg.decisions, seg.elements, strict=True),
            seg.moved,
        )


def test_demos(ingest_dir, seg_dir, mode: str, participants):
    """Every segmented demo of `participants` in `mode`, as `TestDemo`s, in trial order.

    A process keeps the latest participants' demos (`_participant_demos`): the select and
    curve stages plan each participant in many tasks, and building a participant's demos
    from the ingest tables (the general mode's segmenting them again) costs 0.3-1 s.
    """
    inputs = (Path(seg_dir) / mode / "demos.parquet", Path(ingest_dir) / "trials.parquet")
    stamp = tuple((s.st_mtime_ns, s.st_size) for s in map(Path.stat, inputs))
    for p in participants:
        yield from _participant_demos(str(ingest_dir), str(seg_dir), mode, p, stamp)


@functools.lru_cache(maxsize=32)
def _participant_demos(ingest_dir: str, seg_dir: str, mode: str, participant: str, stamp):
    """One participant's `TestDemo`s; `stamp` (the input tables' mtimes and sizes) keys the
    cache, so a rewritten input is read again."""
    demos = _layout_demos if quirks(mode).general_layout else _two_row_demos
    return tuple(demos(ingest_dir, seg_dir, mode, participant))
