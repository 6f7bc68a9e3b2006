"""The modes of the pipeline, with every difference between them in one place.

`reference` does what the authors' MATLAB code does, quirks included (docs/algorithm.md §10);
`corrected` fixes the quirks that are plain bugs; `general` is the corrected mode in the
generalised task-space model (`core.layout`: rows found from the objects, any layout, every
block). See docs/decisions.md for each switch and what it changes.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Quirks:
    """What a mode fixes (True) or replicates (False); Q numbers refer to §10."""

    mirror_left_handed: bool  # Q23: mirror x for left-handed participants
    planar_motion: bool  # Q16: object motion from planar displacement, not x alone
    nearest_block_label: bool  # Q14: an object ending outside every block gets the nearest
    walls_as_bl: bool  # Q24: read the walls in their own (BL) format
    single_normalisation: bool  # Q7: arm displacement divided by L once, as at test time
    fixed_path_label: bool  # Q19: the [1 0] path label on (object, gap), not transposed
    perpendicular_band: bool  # Q6: path-collision band offset perpendicular to the segment
    exact_rect_removal: bool  # Q47: remove a rectangle by exact equality
    clean_validation: bool  # Q26: split the unique rows before oversampling the training part
    consistent_test_features: bool  # Q40, Q11: test-time Cc/Cd features computed as in training
    mean_sweep_direction: bool  # Q9: sweep a link along its ends' mean motion, not the min angle
    paper_metric: bool  # Q32, Q29: E_n as the paper defines it, metrics per fold (not pooled)
    general_layout: bool = False  # the generalised model (core.layout), every block


_SWITCHES = len(dataclasses.fields(Quirks)) - 1
MODES: dict[str, Quirks] = {
    "reference": Quirks(*([False] * _SWITCHES)),
    "corrected": Quirks(*([True] * _SWITCHES)),
    "general": Quirks(*([True] * _SWITCHES), general_layout=True),
}


def quirks(mode: str) -> Quirks:
    """The switches of `mode`; ValueError naming the valid modes otherwise."""
    try:
        return MODES[mode]
    except KeyError:
        raise ValueError(f"unknown mode {mode!r}; valid: {sorted(MODES)}") from None
