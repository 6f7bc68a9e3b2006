"""The HLP planner (docs/algorithm.md §8): scene + trained models in, high-level plan out.

One planner for every mode: the lab's two rows (`rows.TwoRows`, the paper's features and the
mode's quirks) and any layout of N rows (`rows.AnyLayout`, the generalised model). The paper
plans two rows and names the way to more ("the HLP can be run recursively for row pairs");
over N rows this is its §8 with Cc scoring consecutive rows' element pairs:

1. Candidates per row: the gaps Cg accepts and the obstacles Co accepts, or the best scored
   of each if none is (§8 step 1). Gaps narrower than `min_gap_width` are closed. A row whose
   every score is the learners' far-from-data constant is flagged out of distribution and
   planned by the straight-line rule.
2. Paths: one element per row, those whose every consecutive pair Cc accepts (the two best
   scored if none is; §8 step 2); over many rows a beam keeps the best partial paths.
3. Keypoints (§8 step 3), Ra's arm estimate and its collision along each path (§8 step 4).
4. The path with the least arm collision (§8 step 5), or a learned selector's best
   (`core.selection`).

Pure: the models come in through the `Models` protocol (the train stage adapts its
scikit-learn models to it). Planar (x, y) = Unity (x, z), metres, radians.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol

import numpy as np

from pipeline.core import arm, exact
from pipeline.core import geometry as g
from pipeline.core import rows as rw
from pipeline.core import selection as sel
from pipeline.core import taskspace as ts
from pipeline.core.modes import Quirks

SAFETY = 0.2  # sideways shift of axis-block new locations (§8 step 3)
LINK_BAND = ts.HAND_WIDTH / 2
BEAM = 64  # partial paths kept per row: more than a two-row scene's 7 x 7 element pairs


class Models(Protocol):
    """What the planner asks of the five learners."""

    def gaps(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cg: (labels 0/1, positive-class scores) of gap features (k, 5)."""

    def objects(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Co: (labels, scores) of object features (k, 7)."""

    def paths(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cc: (labels, scores) of path features (k, 4)."""

    def direction(self, free: np.ndarray, hand_dir: str, target_dir: str) -> str:
        """Cd: the block an obstacle is moved to."""

    def arm(self, config: np.ndarray, dist: np.ndarray, direction: str) -> np.ndarray:
        """Ra: next (theta_sh, theta_el) from the current one, displacement / L, direction.
        Models may also offer `arm_batch(configs (k, 2), dists (k, 2), directions (k,))`,
        the same for k segments at once (the planner asks it once per segment index)."""


@dataclasses.dataclass(frozen=True)
class Element:
    """A candidate of a row: a gap or an obstacle."""

    kind: str  # gap | object
    index: int  # index into the scene's gaps or obstacles
    rect_c: np.ndarray = dataclasses.field(compare=False)  # equal and hashed by kind, index


@dataclasses.dataclass(frozen=True)
class Step:
    """One segment of a plan: from a start rectangle to an end rectangle."""

    action: str  # gap | object (approach) | new_location (move) | target
    label: str  # 'gap 4', an obstacle name, 'new location', 'Target'
    start_c: np.ndarray
    end_c: np.ndarray
    end_is_object: bool
    direction: str  # dir8 of the segment
    config: np.ndarray  # estimated (theta_sh, theta_el) at the end
    joints: dict[str, np.ndarray]  # estimated neck, shoulder, elbow, hand at the end
    moved_to: str | None = None  # Cd's block, for an object step


@dataclasses.dataclass(frozen=True)
class Plan:
    """The high-level plan and what the evaluation needs of the planner's decisions.

    Attributes:
        decisions, elements: per row 'gap' | 'object' and the chosen Element.
        gap_labels, object_labels: the raw Cg and Co outputs (before the forced fallback).
        candidates: the paper's candidate paths (an Element per row), in its find order,
            and path_collisions their arm collision (the least-collision rule's choice).
        options: what a learned selection chose among (`Options`), if one was asked for.
        collision: the chosen path's arm collision (NaN if it is not a paper candidate).
        ood_rows: rows planned by the straight-line rule, every score of theirs being the
            learners' far-from-data constant.
    """

    steps: tuple[Step, ...]
    collision: float  # total arm collision of the chosen path (0 if it was the only one)
    decisions: tuple[str, ...]
    elements: tuple[Element, ...]
    gap_labels: np.ndarray
    object_labels: np.ndarray
    candidate_paths: int
    path_collisions: tuple[float, ...]
    candidates: tuple[tuple[Element, ...], ...] = ()
    options: Options | None = None
    ood_rows: tuple[int, ...] = ()

    @property
    def moved(self) -> tuple[int, ...]:
        """Obstacle indices the plan moves."""
        return tuple(e.index for e in self.elements if e.kind == "object")


def new_location(rect_bl: np.ndarray, block: str, alpha: float = g.ALPHA) -> np.ndarray:
    """Expected new location of a moved obstacle (§8 step 3), C rectangle of block size."""
    x, y, w, h = rect_bl
    rects = {
        "FF": (x - SAFETY * w, y + h, w, alpha * h),
        "BB": (x - SAFETY * w, y - alpha * h, w, alpha * h),
        "LL": (x - alpha * w, y + SAFETY * h, alpha * w, h),
        "RR": (x + w, y + SAFETY * h, alpha * w, h),
        "FR": (x + w, y + h, alpha * w, alpha * h),
        "FL": (x - alpha * w, y + h, alpha * w, alpha * h),
        "BR": (x + w, y - alpha * h, alpha * w, alpha * h),
        "BL": (x - alpha * w, y - alpha * h, alpha * w, alpha * h),
    }
    bx, by, bw, bh = rects[block]
    return np.array([bx + bw / 2, by + bh / 2, bw, bh])


def _accepted(labels, scores, idx) -> np.ndarray:
    """The accepted ones of `idx`, or the best-scored one if none is (§8 step 1)."""
    if not len(idx):
        return idx
    ok = idx[labels[idx] == 1]
    return ok if len(ok) else idx[[int(np.argmax(scores[idx]))]]


def _far(models, name: str, scores: np.ndarray) -> np.ndarray:
    far = getattr(models, "far", None)
    return far(name, scores) if far is not None else np.zeros(len(scores), bool)


@dataclasses.dataclass(frozen=True)
class Learned:
    """The learners' answers on a scene's elements."""

    gap_labels: np.ndarray
    gap_scores: np.ndarray
    object_labels: np.ndarray
    object_scores: np.ndarray
    gap_features: np.ndarray  # (gaps, 5) Cg's features of every gap
    object_features: np.ndarray  # (obstacles, 7) Co's features of every obstacle


def row_candidates(model: rw.RowModel, learned: Learned, models, min_gap_width: float = 0.0):
    """Per row, the candidate Elements (accepted gaps, then accepted obstacles, §8 step 1),
    and the rows out of distribution (every score far from the data: planned by the
    straight-line rule). Gaps narrower than `min_gap_width` [m] are closed."""
    gap_far = _far(models, "gap", learned.gap_scores)
    obj_far = _far(models, "object", learned.object_scores)
    gaps_c = model.gaps_c
    out, ood = [], []
    for r in range(model.rows):
        gaps, obstacles = rw.row_elements(model, r)
        gaps = gaps[gaps_c[gaps, 2] >= min_gap_width]
        if len(gaps) + len(obstacles) and gap_far[gaps].all() and obj_far[obstacles].all():
            kind, index = rw.line_choice(model, r)
            out.append([Element(kind, index, rw.rect_of(model, kind, index))])
            ood.append(r)
            continue
        out.append(
            [
                Element("gap", int(i), gaps_c[i])
                for i in _accepted(learned.gap_labels, learned.gap_scores, gaps)
            ]
            + [
                Element("object", int(i), model.obstacles_c[i])
                for i in _accepted(learned.object_labels, learned.object_scores, obstacles)
            ]
        )
    return out, tuple(ood)


def pair_scores(model: rw.RowModel, models: Models, candidates) -> list[tuple]:
    """Cc's (labels, scores) of every pair of consecutive rows' candidates (one (n_r,
    n_r+1) matrix each), from one learner call."""
    features = [
        model.path_features(candidates[r], candidates[r + 1]) for r in range(len(candidates) - 1)
    ]
    if not features:
        return []
    labels, scores = models.paths(np.vstack([f.reshape(-1, 4) for f in features]))
    out, at = [], 0
    for f in features:
        n = f.shape[0] * f.shape[1]
        out.append(
            (labels[at : at + n].reshape(f.shape[:2]), scores[at : at + n].reshape(f.shape[:2]))
        )
        at += n
    return out


def candidate_paths(candidates, pairs, beam: int = BEAM) -> list[tuple[int, ...]]:
    """The candidate paths (§8 step 2), an index into each row's candidates: those whose
    every consecutive pair Cc accepts or, if none is, the two best scored. Over N rows a
    beam keeps the `beam` best partial paths (fewest rejected pairs, then the highest
    summed Cc score). Returned in the paper's find order (the last row's index outermost).
    """
    if not candidates:
        return [()]
    partial = [((i,), 0, 0.0) for i in range(len(candidates[0]))]
    for labels, scores in pairs:
        grown = [
            ((*path, j), rejected + int(labels[path[-1], j] == 0), total + scores[path[-1], j])
            for path, rejected, total in partial
            for j in range(labels.shape[1])
        ]
        grown.sort(key=lambda p: (p[1], -p[2]))
        partial = grown[:beam]
    kept = [p for p in partial if p[1] == 0] or partial[:2]
    return sorted((p[0] for p in kept), key=lambda path: path[::-1])


def all_elements(model: rw.RowModel, candidates, ood, min_gap_width: float = 0.0):
    """Per row every element (open gaps, then obstacles): the learned selection's widest
    choice; a row out of distribution keeps its straight-line element."""
    out = []
    for r in range(model.rows):
        if r in ood:
            out.append(candidates[r])
            continue
        gaps, obstacles = rw.row_elements(model, r)
        gaps = gaps[model.gaps_c[gaps, 2] >= min_gap_width]
        out.append(
            [Element("gap", int(i), model.gaps_c[i]) for i in gaps]
            + [Element("object", int(i), model.obstacles_c[i]) for i in obstacles]
        )
    return out


@dataclasses.dataclass(frozen=True)
class Options:
    """What a learned selection chooses among, and what it knows of it.

    Attributes:
        rows: per row its Elements; features: per row (elements, len(selection.FEATURES)).
        paper_paths: the paper's candidate paths, an index into each row's Elements.
    """

    rows: tuple[tuple[Element, ...], ...]
    features: tuple[np.ndarray, ...]
    paper_paths: tuple[tuple[int, ...], ...]

    def path(self, index: tuple[int, ...]) -> tuple[Element, ...]:
        return tuple(self.rows[r][i] for r, i in enumerate(index))


def options(model, learned, rows, paper_paths) -> Options:
    """`Options` over `rows` (per row its Elements); the paper's paths as Element tuples."""
    where = [{e: i for i, e in enumerate(elements)} for elements in rows]
    return Options(
        rows=tuple(tuple(r) for r in rows),
        features=tuple(sel.row_features(model, learned, rows)),
        paper_paths=tuple(tuple(where[r][e] for r, e in enumerate(path)) for path in paper_paths),
    )


def _scene(scene, models: Models, quirks: Quirks, min_gap_width: float):
    """(row model, the learners' answers, per row the paper's candidates, rows out of
    distribution) of a scene."""
    model = rw.row_model(scene, quirks)
    gap_features, object_features = model.gap_features(), model.object_features()
    gap_labels, gap_scores = models.gaps(gap_features)
    obj_labels, obj_scores = models.objects(object_features)
    learned = Learned(
        np.asarray(gap_labels),
        gap_scores,
        np.asarray(obj_labels),
        obj_scores,
        np.asarray(gap_features, float).reshape(-1, 5),
        np.asarray(object_features, float).reshape(-1, 7),
    )
    candidates, ood = row_candidates(model, learned, models, min_gap_width)
    return model, learned, candidates, ood


@dataclasses.dataclass(frozen=True)
class Prepared:
    """A scene's planning work that does not depend on the selection (§8 steps 1-2): its
    row model, the learners' answers, the candidates and the paper's candidate paths.

    Attributes:
        elements: the candidate paths, an Element per row, in the paper's find order.
        quirks, min_gap_width, beam: what they were prepared with (`plan` checks them).
    """

    model: rw.RowModel
    learned: Learned
    candidates: list
    ood: tuple[int, ...]
    occluders: np.ndarray
    elements: list[tuple[Element, ...]]
    quirks: Quirks
    min_gap_width: float
    beam: int


def prepare(
    scene, models: Models, quirks: Quirks, min_gap_width: float = 0.0, beam: int = BEAM
) -> Prepared:
    """The selection-free part of planning `scene` (`Prepared`): computed once, it serves
    a plan by the paper's rule and one by a learned selection alike."""
    model, learned, candidates, ood = _scene(scene, models, quirks, min_gap_width)
    pairs = pair_scores(model, models, candidates)
    paths = candidate_paths(candidates, pairs, beam)
    elements = [tuple(candidates[r][i] for r, i in enumerate(path)) for path in paths]
    return Prepared(
        model,
        learned,
        candidates,
        ood,
        model.path_occluders(),
        elements,
        quirks,
        min_gap_width,
        beam,
    )


def plan(
    scene,
    models: Models,
    lengths: arm.ArmLengths,
    start_config,
    start_joints: dict[str, np.ndarray],
    quirks: Quirks,
    min_gap_width: float = 0.0,
    selector: sel.Selector | None = None,
    beam: int = BEAM,
    describe: bool = False,
    prepared: Prepared | None = None,
) -> Plan:
    """Plan a reach (§8) through a two-row scene (`taskspace.Scene`) or any layout
    (`layout.Layout`): candidates, path classification, keypoints, arm, selection.

    Gaps narrower than `min_gap_width` [m] are closed (never candidates): a robot's scene
    abstraction for a hand wider than a person's; the learned models are unchanged. The
    path with the least arm collision among the paper's candidates is chosen (§8 step 5),
    or `selector`'s best among its options: the same candidates, or (`selector.wide`) every
    combination of the rows' elements, the arm then estimated along the chosen path only.
    `describe` also keeps every combination as the plan's options (the select stage's
    training rows) beside the paper's choice. `prepared` (`prepare` of this scene with these
    models and quirks) skips the work it holds.
    """
    if prepared is None:
        prepared = prepare(scene, models, quirks, min_gap_width, beam)
    elif (prepared.quirks, prepared.min_gap_width, prepared.beam) != (quirks, min_gap_width, beam):
        raise ValueError(
            "prepared with other quirks, min_gap_width or beam than it is planned with: "
            f"{prepared.min_gap_width}, {prepared.beam} against {min_gap_width}, {beam}"
        )
    model, learned, candidates = prepared.model, prepared.learned, prepared.candidates
    ood, occluders, elements = prepared.ood, prepared.occluders, prepared.elements
    wide = describe or bool(getattr(selector, "wide", False))
    rows = all_elements(model, candidates, ood, min_gap_width) if wide else candidates
    opts = options(model, learned, rows, elements) if selector is not None or describe else None
    estimated, collisions = None, np.full(len(elements), np.nan)
    if selector is None or describe:  # the paper's rule: the least arm collision
        segments = [path_segments(model, models, elems) for elems in elements]
        estimated = arm_paths(
            segments, models, lengths, start_config, start_joints, occluders, quirks
        )
        collisions = (
            arm_collisions([sweeps for _, sweeps in estimated], occluders, quirks)
            if len(elements) > 1
            else np.zeros(len(elements))
        )
    if selector is None:
        best = int(np.argmin(collisions)) if len(elements) > 1 else 0  # the first on ties
        steps, chosen = tuple(estimated[best][0]), elements[best]
    else:
        chosen = opts.path(sel.choose(opts.features, selector, None if wide else opts.paper_paths))
        segs = [path_segments(model, models, chosen)]
        steps = tuple(
            arm_paths(segs, models, lengths, start_config, start_joints, occluders, quirks)[0][0]
        )
    collision = collisions[elements.index(chosen)] if chosen in elements else np.nan
    return Plan(
        steps=steps,
        collision=float(collision),
        decisions=tuple(e.kind for e in chosen),
        elements=chosen,
        gap_labels=learned.gap_labels,
        object_labels=learned.object_labels,
        candidate_paths=len(elements),
        path_collisions=tuple(float(c) for c in collisions),
        candidates=tuple(elements),
        options=opts,
        ood_rows=ood,
    )


def path_segments(model: rw.RowModel, models: Models, elements) -> list[tuple]:
    """The segments of one candidate path, new locations inserted (§8 step 3): per segment
    (action, label, start_c, end_c, end_is_object, moved_to)."""
    segments = []
    start_c = np.array([*model.start, 0.0, 0.0])
    for e in elements:
        block = None
        if e.kind == "object":
            block = models.direction(*_direction_query(model, start_c, e))
        segments += _element_segments(model, start_c, e, block)
        start_c = segments[-1][3]
    segments.append(("target", "Target", start_c, model.target_c, False, None))
    return segments


def _direction_query(model: rw.RowModel, start_c: np.ndarray, e: Element):
    """Cd's inputs for obstacle `e` approached from `start_c`: (free fractions, hand_dir,
    target_dir)."""
    bl = model.obstacles_bl[e.index]
    hand_dir = g.dir8(start_c[:2], bl[:2]) or "none"
    target_dir = g.dir8(bl[:2], model.target_bl[:2]) or "none"
    return model.direction_free(e.index), hand_dir, target_dir


def _element_segments(model: rw.RowModel, start_c: np.ndarray, e: Element, block: str | None):
    """Through a gap, or to an obstacle and on to the expected new location of Cd's
    `block`."""
    if e.kind == "gap":
        return [("gap", f"gap {e.index + 1}", start_c, e.rect_c, False, None)]
    new_c = new_location(model.obstacles_bl[e.index], block)
    return [
        ("object", model.names[e.index], start_c, e.rect_c, True, block),
        ("new_location", "new location", e.rect_c, new_c, False, None),
    ]


def _arm_predict(models: Models, configs: np.ndarray, dists: np.ndarray, directions) -> np.ndarray:
    """Ra's next configurations (k, 2), in one batched call when the models have one."""
    batch = getattr(models, "arm_batch", None)
    if batch is not None:
        return np.asarray(batch(configs, dists, directions), float).reshape(-1, 2)
    return np.array(
        [models.arm(c, d, k) for c, d, k in zip(configs, dists, directions, strict=True)], float
    ).reshape(-1, 2)


def arm_paths(
    paths_segments,
    models: Models,
    lengths: arm.ArmLengths,
    config,
    joints,
    occluders: np.ndarray,
    quirks: Quirks,
):
    """Per path (steps, sweeps): the estimated configuration and joints per segment, and per
    segment the link sweep (old joints, new joints, which occluders count) for
    `arm_collisions`. Ra is asked once per segment index for every path that has it.

    Occluders are removed cumulatively along the path (an object stops being an obstacle
    from the segment that approaches it on).
    """
    n = len(paths_segments)
    configs = np.tile(np.asarray(config, float), (n, 1))
    joints = [{k: np.asarray(v, float) for k, v in joints.items()} for _ in range(n)]
    include = [np.ones(len(occluders), bool) for _ in range(n)]
    start_is_object = [False] * n
    steps = [[] for _ in range(n)]
    sweeps = [[] for _ in range(n)]
    for s in range(max((len(p) for p in paths_segments), default=0)):
        active = [k for k in range(n) if s < len(paths_segments[k])]
        segs = [paths_segments[k][s] for k in active]
        directions = [g.dir8(seg[2][:2], seg[3][:2]) or "none" for seg in segs]
        dists = np.array([(seg[3][:2] - seg[2][:2]) / lengths.total for seg in segs])
        new_configs = _arm_predict(models, configs[active], dists, directions)
        for k, seg, direction, new_config in zip(
            active, segs, directions, new_configs, strict=True
        ):
            action, label, start_c, end_c, end_is_object, moved_to = seg
            new_joints = arm.forward_kinematics(end_c[:2], new_config, lengths)
            for rect, flag in ((start_c, start_is_object[k]), (end_c, end_is_object)):
                if flag:
                    include[k] &= ~g.same_rect(occluders, rect, quirks.exact_rect_removal)
            sweeps[k].append((joints[k], new_joints, include[k].copy()))
            steps[k].append(
                Step(
                    action,
                    label,
                    start_c,
                    end_c,
                    end_is_object,
                    direction,
                    new_config,
                    new_joints,
                    moved_to,
                )
            )
            configs[k], joints[k] = new_config, new_joints
            start_is_object[k] = end_is_object
    return list(zip(steps, sweeps, strict=True))


LINKS = (("neck", "shoulder"), ("shoulder", "elbow"), ("elbow", "hand"))


def arm_collision(sweeps, occluders_c: np.ndarray, quirks: Quirks) -> float:
    """Sweep of the three links from old to new joints, summed over segments (§8 step 4).

    Args:
        sweeps: per segment (old joints, new joints, which occluders count).

    Each link is swept along its motion: angle min(atan2 of its two ends' motions) (the
    reference, Q9) or the angle of their mean motion, band 0.025 m behind and
    0.025 m + the largest end motion ahead.
    """
    if len(occluders_c) == 0 or not sweeps:
        return 0.0
    return float(_link_sweeps(sweeps, occluders_c, quirks).sum())


def arm_collisions(paths_sweeps: list, occluders_c: np.ndarray, quirks: Quirks) -> np.ndarray:
    """`arm_collision` of several paths' sweeps in one batched lso call, shape (paths,)."""
    counts = [len(s) * len(LINKS) for s in paths_sweeps]
    if len(occluders_c) == 0 or not sum(counts):
        return np.zeros(len(paths_sweeps))
    values = _link_sweeps([s for sweeps in paths_sweeps for s in sweeps], occluders_c, quirks)
    ends = np.cumsum(counts)
    return np.array([values[e - c : e].sum() for c, e in zip(counts, ends, strict=True)])


def _link_sweeps(sweeps, occluders_c: np.ndarray, quirks: Quirks) -> np.ndarray:
    """lso of every link sweep of `sweeps`, shape (segments * 3,). A link's band is offset
    along the direction its two joints moved: their mean, or (the reference) the one of the
    lesser arctan2 angle."""
    p_i, p_f, moved, r_end, include = [], [], [], [], []
    for old, new, keep in sweeps:
        for a, b in LINKS:
            da, db = new[a] - old[a], new[b] - old[b]
            if quirks.mean_sweep_direction:
                moved.append((da + db) / 2)
            else:
                moved.append(db if _angle_less(db, da) else da)  # min() keeps the first on ties
            r_end.append(LINK_BAND + max(np.hypot(*da), np.hypot(*db)))
            p_i.append(old[a])
            p_f.append(old[b])
            include.append(keep)
    return g.lso_batch(
        np.array(p_i),
        np.array(p_f),
        LINK_BAND,
        np.array(r_end),
        occluders_c,
        None,
        flip=True,
        include=np.array(include),
        heading=exact.heading(*np.array(moved).T),
    )


def _angle_less(u: np.ndarray, v: np.ndarray) -> bool:
    """arctan2 of u below that of v; when the two are within 1e-9 rad (where CPUs' arctan2
    may differ in the last bit), decided exactly by the sign of the cross product."""
    a, b = np.arctan2(u[1], u[0]), np.arctan2(v[1], v[0])
    if abs(a - b) > 1e-9:
        return bool(a < b)
    return bool(u[0] * v[1] - u[1] * v[0] > 0)
