"""Vocabulary of the HLP VR dataset: file names, bodies, columns and codes.

Everything the readers and schemas need to know about the dataset's layout lives here
(see `../shared/data/README.md` and docs/algorithm.md §1). Frame: Unity, metres, x to the
participant's right, y up, z away from the participant; rotations are Unity Euler angles in
degrees; `time` is VR session time in seconds.
"""

from __future__ import annotations

import re

SAMPLE_RATE_HZ = 90.0

# Trackers: source file stem -> body key used in column names.
TRACKERS: dict[str, str] = {
    "HandTracker": "hand",
    "WristTracker": "wrist",
    "ElbowTracker": "elbow",
    "ShoulderTracker": "shoulder",
}
TARGET = "Target"
# Obstacles: source name -> body key. A "-1" suffix marks the second (far) row.
OBSTACLES: dict[str, str] = {
    "FailOnTouchObstacleShort": "obstacle_short",
    "FailOnTouchObstacleMed": "obstacle_med",
    "FailOnTouchObstacleLong": "obstacle_long",
    "FailOnTouchObstacleShort-1": "obstacle_short_1",
    "FailOnTouchObstacleMed-1": "obstacle_med_1",
    "FailOnTouchObstacleLong-1": "obstacle_long_1",
}
OBJECTS: dict[str, str] = {TARGET: "target", **OBSTACLES}
BODIES: dict[str, str] = {**TRACKERS, **OBJECTS}
BODY_KEYS: tuple[str, ...] = tuple(BODIES.values())
TRACKER_KEYS: tuple[str, ...] = tuple(TRACKERS.values())

POSE_FIELDS: tuple[str, ...] = ("pos_x", "pos_y", "pos_z", "rot_x", "rot_y", "rot_z")
TRACKER_HEADER = "time," + ",".join(POSE_FIELDS)

# Rows of scene_layout_TNNN.csv and the kind of each.
SCENE_ITEMS: dict[str, str] = {
    "TableTop": "table",
    "StartPoint": "start",
    "EndPoint": "end",
    "ShelfBoundary": "boundary",
    "LeftBoundary": "boundary",
    "RightBoundary": "boundary",
    "BackBoundary": "boundary",
}
LAYOUT_HEADER = "object,x,y,z,width,height,depth"
INTERACTION_HEADER = "start_time,end_time,dominant_object,non_dominant_object,interaction_type"
INTERACTION_TYPES = frozenset({"PickedUp", "Pushed", "LeftGate", "RightGate"})
# Arm parts that appear as dominant_object (besides object names, for object-object contacts).
ARM_PARTS = frozenset({"Hand", "HandToWrist", "WristToElbow"})

OUTCOMES = frozenset(
    {
        "Success",
        "ArmInteraction",
        "KnockedOverObstacle",
        "HitBoundary",
        "TargetObstacleCollision",
        "FirstHalfTimeout",
        "WrongObject",
        "StartTimeout",
    }
)
# block_num in trial_results.csv -> block name
BLOCKS: dict[int, str] = {1: "practice", 2: "structured", 3: "unstructured"}
BLOCK_NAMES = tuple(BLOCKS.values())  # every block, in order: the general mode's

PARTICIPANT_RE = re.compile(r"^sub_\d{2}$")
TRIAL_DIR_RE = re.compile(r"^T(\d{3})$")
MOVEMENT_RE = re.compile(r"^(?P<stem>.+)_movement_T(?P<trial>\d{3})\.csv$")


# What describes a trial, in the order the MCAP metadata and the recordings show it.
TRIAL_KEYS = (
    "participant",
    "trial",
    "block",
    "outcome",
    "shared_trial",
    "trial_name",
    "handedness",
    "n_samples",
)
OBSTACLE_PREFIX = "FailOnTouchObstacle"
OBSTACLE_HEIGHT = 0.12  # m, every VR obstacle's height


def display_name(name: str) -> str:
    """A short name for an object: 'FailOnTouchObstacleMed-1' -> 'Med-1'."""
    return name.removeprefix(OBSTACLE_PREFIX)


def trial_dir(trial: int) -> str:
    """Folder name of a trial number, e.g. 25 -> 'T025'."""
    return f"T{trial:03d}"


def object_header(name: str) -> str:
    """Expected header line of an object's movement file."""
    return "time," + ",".join(f"{name}_{f}" for f in POSE_FIELDS)
