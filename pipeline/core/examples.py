"""State-action training examples of each decision learner from one segmented
demonstration (docs/algorithm.md §6). Pure numpy."""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.core import geometry as g
from pipeline.core import taskspace as ts
from pipeline.core.modes import Quirks
from pipeline.core.segmentation import Rejected, Segmentation

TRAIN_PATH_NORMALISER = ts.TABLE_WIDTH  # Cc dist and overlap in training (Q40)
ROW_ELEMENT_IS_OBJECT = np.array([False] * 4 + [True] * 3)


@dataclasses.dataclass(frozen=True)
class DirectionExample:
    """One Cd example: a moved obstacle's state and the block it was moved to."""

    obj: str
    free: np.ndarray  # (8,) free fractions, order geometry.BLOCKS
    hand_dir: str
    target_dir: str
    label: str
    overlaps_any_block: bool


def gap_examples(seg: Segmentation, scene: ts.Scene):
    """Cg (§6.1): (features (8, 5), labels (8,)) for trials not moving in both rows, else None."""
    if sum(seg.interaction) == 2:
        return None
    return ts.gap_features(scene), seg.labels_gap


def object_examples(seg: Segmentation, scene: ts.Scene):
    """Co (§6.2): (features (6, 7), labels (6,)) for trials that moved something, else None."""
    if sum(seg.interaction) == 0:
        return None
    labels = np.array([int(n in seg.moved) for n in scene.names])
    return ts.object_features(scene), labels


def moving_direction(scene: ts.Scene, index: int, final_xy: np.ndarray, nearest: bool):
    """Cd label (§6.3): the block of the original position that the final position overlaps
    most (first in block order on ties); with none overlapped, 'FF' (reference, Q14) or the
    nearest block (corrected). Returns (label, overlaps any block)."""
    rect = scene.obstacles_bl[index]
    blocks = g.direction_blocks(rect)
    final = np.array([final_xy[0] - rect[2] / 2, final_xy[1] - rect[3] / 2, rect[2], rect[3]])
    overlap = g.area(blocks, final[None, :])
    if overlap.max() > 0 or not nearest:
        return g.BLOCKS[int(np.argmax(overlap))], bool(overlap.max() > 0)
    return g.BLOCKS[int(np.argmin(g.rect_distance(blocks, final[None, :])))], False


def direction_example(
    scene, index: int, final_xy, approach_direction: str, free: np.ndarray, nearest: bool
) -> DirectionExample:
    """Cd's example of obstacle `index` of a two-row scene or a layout: its free fractions
    `free`, the hand's approach direction, the direction to the target and the block it was
    moved to (`moving_direction`)."""
    label, hit = moving_direction(scene, index, final_xy, nearest)
    return DirectionExample(
        obj=scene.names[index],
        free=free,
        hand_dir=approach_direction,
        target_dir=g.dir8(scene.obstacles_bl[index, :2], scene.target_bl[:2]) or "none",
        label=label,
        overlaps_any_block=hit,
    )


def direction_examples(
    seg: Segmentation, scene: ts.Scene, final_positions: dict, quirks: Quirks
) -> list[DirectionExample]:
    """Cd (§6.3): one example per moved obstacle, in file order."""
    out = []
    for index, name in enumerate(scene.names):
        if name not in seg.moved:
            continue
        row = 1 if index < 3 else 2
        approach = next(k for k in seg.keypoints if k.kind == "approach" and k.row == row)
        free = ts.direction_free(scene, index)
        out.append(
            direction_example(
                scene, index, final_positions[name], approach.direction, free,
                quirks.nearest_block_label,
            )
        )  # fmt: skip
    return out


def path_label(seg: Segmentation, scene: ts.Scene, quirks: Quirks) -> tuple[int, int]:
    """The (I, J) cell, 1-based row-1 and row-2 element ids, of the human's path (§6.4)."""
    gaps = [int(i) + 1 for i in np.flatnonzero(seg.labels_gap)]
    objects = sorted(scene.names.index(m) + 1 for m in seg.moved)
    flags = seg.interaction
    try:
        if flags == (0, 0):
            cell = (gaps[0], gaps[1] - 4)
        elif flags == (1, 1):
            cell = (objects[0] + 4, objects[1] + 1)
        elif flags == (0, 1):
            cell = (gaps[0], objects[0] + 1)
        else:
            gap = (gaps[1] if len(gaps) > 1 else gaps[0]) - 4
            cell = (objects[0] + 4, gap) if quirks.fixed_path_label else (gap, objects[0] + 4)
    except IndexError:
        raise Rejected("no_path_label", f"interaction {flags} without its gaps/objects") from None
    if not all(1 <= c <= 7 for c in cell):
        raise Rejected("no_path_label", f"path label cell {cell} is outside the 7 x 7 grid")
    return cell


def path_examples(seg: Segmentation, scene: ts.Scene, quirks: Quirks):
    """Cc (§6.4): (features (7, 7, 4), labels (7, 7)) over all row-1 x row-2 element pairs."""
    features = ts.path_features(
        scene,
        ts.row_elements(scene, 0),
        ts.row_elements(scene, 1),
        ROW_ELEMENT_IS_OBJECT,
        ROW_ELEMENT_IS_OBJECT,
        TRAIN_PATH_NORMALISER,
        walls_as_bl=quirks.walls_as_bl,
        perpendicular=quirks.perpendicular_band,
        exact_removal=quirks.exact_rect_removal,
    )
    labels = np.zeros((7, 7), dtype=np.int8)
    i, j = path_label(seg, scene, quirks)
    labels[i - 1, j - 1] = 1
    return features, labels


def arm_examples(seg: Segmentation, quirks: Quirks):
    """Ra (§6.5): per keypoint transition, (current config, displacement, direction, next).

    The displacement is distance_moved / L (single normalisation, corrected) or divided by L
    once more (reference, Q7).
    """
    kps = seg.keypoints
    scale = 1.0 if quirks.single_normalisation else seg.lengths.total
    current = np.array([k.config for k in kps[:-1]])
    dist = np.array([k.displacement / scale for k in kps[1:]])
    direction = [k.direction for k in kps[1:]]
    nxt = np.array([k.config for k in kps[1:]])
    return current, dist, direction, nxt
