"""Arm quantities of docs/algorithm.md §5.1 and §5.8: neck, link lengths, configuration
angles and the planar forward kinematics of §8 step 4. Planar (x, y) = Unity (x, z), metres,
radians."""

from __future__ import annotations

import dataclasses

import numpy as np

from pipeline.core.geometry import ang


@dataclasses.dataclass(frozen=True)
class ArmLengths:
    """Mean link lengths over a trial [m]: shoulder-elbow, elbow-hand, and their sum."""

    l_se: float
    l_eh: float

    @property
    def total(self) -> float:
        return self.l_se + self.l_eh


# A typical right arm of the dataset (means over its first samples): link lengths, and the
# shoulder and elbow relative to the hand at the start [m]. For scenes without a person.
TYPICAL_LENGTHS = ArmLengths(0.18, 0.24)
TYPICAL_SHOULDER = (0.14, -0.32)
TYPICAL_ELBOW = (0.10, -0.19)


def start_state(hand, shoulder, elbow, lengths: ArmLengths):
    """(lengths, configuration, joints) of an arm at the start of a reach: the planner's
    inputs (§8), the neck placed as in §5.1 (L0 = |S - E| to -x)."""
    hand, shoulder, elbow = (np.asarray(v, float) for v in (hand, shoulder, elbow))
    neck_xy = neck(shoulder[None], elbow[None])[0]
    config = configuration(hand, elbow, shoulder, neck_xy)
    joints = {"neck": neck_xy, "shoulder": shoulder, "elbow": elbow, "hand": hand}
    return lengths, config, joints


def typical_start_state(hand):
    """`start_state` of the typical arm with its hand at `hand` (x, y) [m]."""
    hand = np.asarray(hand, float)
    return start_state(hand, hand + TYPICAL_SHOULDER, hand + TYPICAL_ELBOW, TYPICAL_LENGTHS)


def link_lengths(hand: np.ndarray, elbow: np.ndarray, shoulder: np.ndarray) -> ArmLengths:
    """Mean |S - E| and |E - H| over all samples (§5.1)."""
    return ArmLengths(
        float(np.mean(np.linalg.norm(shoulder - elbow, axis=1))),
        float(np.mean(np.linalg.norm(elbow - hand, axis=1))),
    )


def neck(shoulder: np.ndarray, elbow: np.ndarray) -> np.ndarray:
    """Neck Nk[t] = (S_x[t] - L0, S_y[t]), L0 = |S[0] - E[0]| (§5.1; always to -x, Q23)."""
    l0 = np.linalg.norm(shoulder[0] - elbow[0])
    return np.column_stack([shoulder[:, 0] - l0, shoulder[:, 1]])


def configuration(hand, elbow, shoulder, neck_xy) -> np.ndarray:
    """(theta_sh, theta_el) per sample (§5.8), shape (..., 2), unsigned radians."""
    theta_sh = ang(neck_xy - shoulder, elbow - shoulder)
    theta_el = ang(shoulder - elbow, hand - elbow)
    return np.stack([theta_sh, theta_el], axis=-1)


def forward_kinematics(hand_xy, config, lengths: ArmLengths) -> dict[str, np.ndarray]:
    """Joints from the hand position and (theta_sh, theta_el) (§8 step 4, right arm)."""
    th_sh, th_el = config
    psi = th_sh + th_el - np.pi
    elbow = np.array(
        [hand_xy[0] + lengths.l_eh * np.cos(psi), hand_xy[1] - lengths.l_eh * np.sin(psi)]
    )
    phi = np.pi - th_sh
    shoulder = np.array(
        [elbow[0] - lengths.l_se * np.cos(phi), elbow[1] - lengths.l_se * np.sin(phi)]
    )
    neck_xy = np.array([shoulder[0] - lengths.l_se, shoulder[1]])
    return {"neck": neck_xy, "shoulder": shoulder, "elbow": elbow, "hand": np.asarray(hand_xy)}
