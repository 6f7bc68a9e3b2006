"""The HLP similarity metric (docs/algorithm.md §9) between a plan and a demonstration.

s_HLP = 1 / (2 N_R) * sum_n I(D_n) (I(D_n) + I(E_n)), N_R = 2 rows: D_n says whether the
row's decision (gap or object) matches, E_n whether the element does. Values 0, .25, .5, .75, 1.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Human:
    """What the human did per row: decision ('gap' | 'object'), element, and the ground
    truth flags the reference compares raw classifier outputs with."""

    decisions: tuple[str, str]
    elements: tuple[int, int]  # gap index or obstacle index (0-based) per row
    gap_flags: np.ndarray  # (m,) gaps gone through, zeroed in object rows
    object_flags: np.ndarray  # (n,) obstacles moved


def s_hlp(d, e) -> float:
    """s_HLP = 1 / (2 N_R) * sum_n I(D_n) (I(D_n) + I(E_n)) of per-row flags d, e (0/1)."""
    return sum(dn * (dn + en) for dn, en in zip(d, e, strict=True)) / (2 * len(d))


def agreement(a, b) -> float:
    """s_HLP between two sets of per-row choices ((kind, element), ...): the paper's
    definition, D_n = same kind, E_n = same element too."""
    d = [int(ka == kb) for (ka, _), (kb, _) in zip(a, b, strict=True)]
    e = [int(dn and ea == eb) for dn, (_, ea), (_, eb) in zip(d, a, b, strict=True)]
    return s_hlp(d, e)


@dataclasses.dataclass(frozen=True)
class Score:
    d: tuple[int, int]
    e: tuple[int, int]

    @property
    def s_hlp(self) -> float:
        return s_hlp(self.d, self.e)


def score_elements(human: Human, decisions, elements) -> Score:
    """The paper's definition: E_n = the chosen element is the human's (same kind and id)."""
    d = tuple(int(h == p) for h, p in zip(human.decisions, decisions, strict=True))
    e = tuple(
        int(bool(dn) and he == pe) for dn, he, pe in zip(d, human.elements, elements, strict=True)
    )
    return Score(d, e)


def score_reference(
    human: Human, decisions, gap_labels, object_labels, gap_row, obstacle_row
) -> Score:
    """The authors' code (§9 steps 3-5, Q32): E_n compares the raw classifier outputs of the
    whole row with the ground truth, for the planned action's kind, even when D_n = 0."""
    d = tuple(int(h == p) for h, p in zip(human.decisions, decisions, strict=True))
    e = []
    for r, kind in enumerate(decisions):
        if kind == "gap":
            rows = gap_row == r
            e.append(int(np.array_equal(human.gap_flags[rows], np.asarray(gap_labels)[rows])))
        else:
            rows = obstacle_row == r
            e.append(int(np.array_equal(human.object_flags[rows], np.asarray(object_labels)[rows])))
    return Score(d, tuple(e))
