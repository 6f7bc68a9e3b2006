"""The scene-held-out protocol, pure: folds over the shared scenes and the participants
together, and the human ceiling of each test trial from everyone else who did its scene.

A fold k holds out a group of participants P_k and a group of the shared scenes S_k. Its
learners and its selector (inner groups included) learn from the other participants, and
from none of anyone's demos of a scene in S_k; it is tested on P_k's demos of S_k. So a test
trial's scene and its person are both new to everything that planned it. A scene and its
mirror image are one scene here (`scene_classes`): 20 of the 30 shared scenes are mirror
pairs (left_free_1 and right_free_1, ...), and the corrected mode mirrors a left-hander's
scene, so a left-hander's left_free_1 is right_free_1 to the planner.

The ceiling of a test trial (person p on scene s) is read from the other people who did s:
- `loo_majority`: per row the others' most common decision, then their most common element
  of it (ties to the first met), scored against p;
- `pairwise`: the mean of p's agreement with each other person's plan;
- `best_plan`: the single plan that agrees best with everyone who did s, p included (per
  row the element with the highest mean agreement): no planner that gives one plan a scene
  can score higher on average.
Choices are (kind, element) per row in the scene's own (unmirrored) indices.
"""

from __future__ import annotations

import dataclasses
from collections import Counter

import numpy as np

Choices = tuple[tuple[str, int], ...]


@dataclasses.dataclass(frozen=True)
class Fold:
    """One fold: its test participants and its held-out scenes (the shared scenes' names)."""

    index: int
    participants: tuple[str, ...]
    scenes: tuple[str, ...]


def mirror_key(key: tuple) -> tuple:
    """The scene key (`plan.demos.scene_key`: obstacles (name, x, y), target, start,
    mm) of the layout mirrored left to right."""
    obstacles, target, start = key
    flipped = tuple(sorted((name, -x, y) for name, x, y in obstacles))
    return (flipped, (-target[0], target[1]), (-start[0], start[1]))


def scene_classes(keys: dict[str, tuple]) -> list[tuple[str, ...]]:
    """The scenes grouped with their mirror images ({name: scene key}), sorted."""
    by_key = {k: name for name, k in keys.items()}
    classes = {tuple(sorted({name, by_key.get(mirror_key(k), name)})) for name, k in keys.items()}
    return sorted(classes)


def folds(participants: list[str], classes: list[tuple[str, ...]], k: int, seed: int) -> list[Fold]:
    """k folds: the participants and the scene classes (a scene and its mirror) each
    shuffled (seeded) into k groups, the i-th group of each held out together."""
    if not 2 <= k <= min(len(participants), len(classes)):
        raise ValueError(
            f"{k} folds for {len(participants)} participants and {len(classes)} scene classes;"
            f" expected 2 to {min(len(participants), len(classes))}"
        )
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))
    people = np.array(sorted(participants))[rng.permutation(len(participants))]
    order = rng.permutation(len(classes))
    places = [[classes[i] for i in part] for part in np.array_split(order, k)]
    return [
        Fold(i, tuple(sorted(str(p) for p in ps)), tuple(sorted(s for c in cs for s in c)))
        for i, (ps, cs) in enumerate(zip(np.array_split(people, k), places, strict=True))
    ]


def agreement(person: Choices, plan: Choices) -> float:
    """s_HLP of `plan` against `person`: the mean over rows of D (D + E) / 2."""
    if not person:
        return 1.0
    return float(
        np.mean([(h[0] == c[0]) * (1 + (h == c)) / 2 for h, c in zip(person, plan, strict=True)])
    )


def majority(others: list[Choices]) -> Choices:
    """Per row the most common decision of `others`, then their most common element of it."""
    vote = []
    for r in range(len(others[0])):
        kind = Counter(c[r][0] for c in others).most_common(1)[0][0]
        element = Counter(c[r][1] for c in others if c[r][0] == kind).most_common(1)[0][0]
        vote.append((kind, element))
    return tuple(vote)


def best_plan(people: list[Choices]) -> Choices:
    """The plan with the highest mean agreement over `people`: per row, among the elements
    anyone chose, the one whose mean D (D + E) / 2 is highest (the first met on ties)."""
    plan = []
    for r in range(len(people[0])):
        seen = list(dict.fromkeys(c[r] for c in people))
        score = [np.mean([(c[r][0] == e[0]) * (1 + (c[r] == e)) / 2 for c in people]) for e in seen]
        plan.append(seen[int(np.argmax(score))])
    return tuple(plan)


def ceiling(person: str, scene_people: dict[str, Choices]) -> dict | None:
    """The ceiling of `person`'s trial on a scene whose people's choices are `scene_people`
    (the person among them); None when nobody else did the scene."""
    mine = scene_people[person]
    others = [c for p, c in scene_people.items() if p != person]
    if not others:
        return None
    return {
        "loo_majority": agreement(mine, majority(others)),
        "pairwise": float(np.mean([agreement(mine, c) for c in others])),
        "best_plan": agreement(mine, best_plan(list(scene_people.values()))),
        "others": len(others),
    }
