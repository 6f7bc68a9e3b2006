"""Plan every segmented demo of a fold's test participants and score it against the person,
beside the baselines, in every mode through one planner.

Methods, each scored the same way row for row (`score`):
    hlp           the paper's least-collision selection
    hlp_learned   the learned selection among the same candidates (a fold's selector)
    line          the straight-line rule: per row the obstacle the start-target line runs
                  into, else the gap it passes through (it moves every obstacle on the line)
    majority      on a scene some of the fold's training participants did: per row their
                  most common decision, and their most common element of that kind
    random        per row any of its elements, uniformly
    hlp_oracle    the best, for this person, of the paper's candidates (a diagnostic of the
                  selection, not a planner)
    hlp_oracle_options  the same of the paths the learned selection chose among

Per trial and method: s_HLP = 1/(2N) sum_n D_n (D_n + E_n) over the N rows (D_n the same
decision, E_n the same element too: the paper's definition), I(D), I(E), exact-set
agreement and the Jaccard index of the obstacles moved. The two-row modes also keep Table
I's columns: the reference's E_n (raw classifier outputs, Q32), the learners' accuracies and
the arm configuration error.
"""

from __future__ import annotations

import time
from collections import Counter, defaultdict
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pipeline.core import metric
from pipeline.core import rows as rw
from pipeline.core.modes import quirks
from pipeline.core.planner import Plan, plan, prepare
from pipeline.learning.selector import LearnedSelector
from pipeline.models import TrainedModels
from pipeline.plan.demos import Choices, TestDemo, test_demos, unmirror

BASELINES = ("line", "majority", "random")
METHODS = ("hlp", "hlp_learned", *BASELINES, "hlp_oracle", "hlp_oracle_options")


def score(demo: TestDemo, choices: Choices, moved) -> dict:
    """One plan's choices and moved set against the person (module docstring)."""
    d = [int(h[0] == c[0]) for h, c in zip(demo.choices, choices, strict=True)]
    e = [int(dn and h == c) for dn, h, c in zip(d, demo.choices, choices, strict=True)]
    union = set(demo.moved) | set(moved)
    n = len(d)
    return {
        "s_hlp": metric.s_hlp(d, e) if n else 1.0,
        "i_d": sum(d) / n if n else 1.0,
        "i_e": sum(e) / n if n else 1.0,
        "exact": set(demo.moved) == set(moved),
        "jaccard": len(set(demo.moved) & set(moved)) / len(union) if union else 1.0,
        "moved_human": len(demo.moved),
        "moved_plan": len(set(moved)),
        "_d": d,
        "_e": e,
    }


def _agreement(human: tuple[str, int], e) -> float:
    """D_n (D_n + E_n) / 2 of one row's element against the person's choice."""
    return (human[0] == e.kind) * (1 + (human == (e.kind, e.index))) / 2


def row_agreements(demo: TestDemo, paths) -> list[list[float]]:
    """Per path (an Element per row), per row: D_n (D_n + E_n) / 2 against the person."""
    return [[_agreement(h, e) for h, e in zip(demo.choices, p, strict=True)] for p in paths]


def element_agreements(demo: TestDemo, rows) -> list[list[float]]:
    """Per row (its Elements), per element: D_n (D_n + E_n) / 2 against the person."""
    return [[_agreement(h, e) for e in row] for h, row in zip(demo.choices, rows, strict=True)]


def majority_choices(ingest_dir, seg_dir, mode: str, participants) -> dict[tuple, list[Choices]]:
    """Per scene (`scene_key`), the unmirrored choices of each of `participants` who did it."""
    out = defaultdict(list)
    for demo in test_demos(ingest_dir, seg_dir, mode, participants):
        out[demo.scene_key].append(unmirror(demo.scene, demo.choices, demo.mirrored))
    return dict(out)


def majority_plan(demo: TestDemo, others: list[Choices]) -> Choices:
    """Per row the most common decision of `others`, then their most common element of that
    kind (ties to the first met), in the demo's own (maybe mirrored) indices."""
    vote = []
    for r in range(len(demo.choices)):
        kind = Counter(c[r][0] for c in others).most_common(1)[0][0]
        element = Counter(c[r][1] for c in others if c[r][0] == kind).most_common(1)[0][0]
        vote.append((kind, element))
    return unmirror(demo.scene, tuple(vote), demo.mirrored)


def random_plan(demo: TestDemo, rng: np.random.Generator) -> Choices:
    """Per row any of its gaps and obstacles, uniformly."""
    model = rw.row_model(demo.scene, quirks("corrected"))
    out = []
    for r in range(model.rows):
        gaps, obstacles = rw.row_elements(model, r)
        options = [("gap", int(i)) for i in gaps] + [("object", int(i)) for i in obstacles]
        out.append(options[int(rng.integers(len(options)))])
    return tuple(out)


def line_moved(demo: TestDemo) -> set[int]:
    """The straight-line rule's moved set: every row obstacle the line runs into."""
    model = rw.row_model(demo.scene, quirks("corrected"))
    hit = (model.obstacle_row >= 0) & rw.on_line(model.obstacle_intervals())
    return {int(k) for k in np.flatnonzero(hit)}


def _label(scene, kind: str, index: int) -> str:
    return scene.names[index] if kind == "object" else f"gap {index + 1}"


def _choices_of(p: Plan) -> Choices:
    return tuple((e.kind, e.index) for e in p.elements)


def _two_row_columns(demo: TestDemo, p: Plan, q, scored: dict) -> dict:
    """Table I's columns of a two-row plan: both E_n definitions, the learners' accuracies
    and the arm configuration error."""
    human, scene = demo.human, demo.scene
    ref = metric.score_reference(
        human, p.decisions, p.gap_labels, p.object_labels, scene.gap_row, scene.obstacle_row
    )
    paper = metric.Score(tuple(scored["_d"]), tuple(scored["_e"]))
    used = paper if q.paper_metric else ref
    plan_cfg = np.array([s.config for s in p.steps])
    match = p.decisions == human.decisions and len(plan_cfg) == len(demo.configs)
    err = (plan_cfg - demo.configs) if match else None
    return {
        "human_row1": human.decisions[0],
        "human_row2": human.decisions[1],
        "plan_row1": p.decisions[0],
        "plan_row2": p.decisions[1],
        "human_element1": human.elements[0],
        "human_element2": human.elements[1],
        "plan_element1": p.elements[0].index,
        "plan_element2": p.elements[1].index,
        "d1": used.d[0],
        "d2": used.d[1],
        "e1": used.e[0],
        "e2": used.e[1],
        "s_hlp": used.s_hlp,
        "s_hlp_reference": ref.s_hlp,
        "s_hlp_paper": paper.s_hlp,
        "e1_paper": paper.e[0],
        "e2_paper": paper.e[1],
        "e1_reference": ref.e[0],
        "e2_reference": ref.e[1],
        "gap_correct": int((p.gap_labels == human.gap_flags).sum()),
        "gaps": len(human.gap_flags),
        "object_correct": int((p.object_labels == human.object_flags).sum()),
        "objects": len(human.object_flags),
        "config_sq_error_sh": float((err[:, 0] ** 2).sum()) if match else None,
        "config_sq_error_el": float((err[:, 1] ** 2).sum()) if match else None,
        "config_count": len(demo.configs) if match else 0,
        "interaction": demo.interaction,
    }


def _selector(selectors_dir, mode: str, fold: int, unseen: list[str]) -> LearnedSelector | None:
    """The fold's selector in `selectors_dir` (None: no learned selection)."""
    if selectors_dir is None:
        return None
    return LearnedSelector(Path(selectors_dir) / mode / f"fold_{fold}", mode, fold, unseen)


Planned = dict[str, tuple[Choices, set, Plan | None]]  # method -> (choices, moved, plan)


def _moved(choices: Choices) -> set[int]:
    return {i for k, i in choices if k == "object"}


def _baselines(demo: TestDemo, p: Plan, learned: Plan | None, selector, others: dict,
               rng: np.random.Generator, q) -> Planned:  # fmt: skip
    """The baselines and diagnostics of one demo, beside HLP's plan `p` (and the learned
    selection's `learned`): the line rule, the majority of the others who did the scene,
    random, and the oracles of the paper's candidates and of the selection's options."""
    line = tuple(rw.line_plan(rw.row_model(demo.scene, q)))
    plans: Planned = {"line": (line, line_moved(demo), None)}
    if demo.scene_key in others:
        vote = majority_plan(demo, others[demo.scene_key])
        plans["majority"] = (vote, _moved(vote), None)
    rand = random_plan(demo, rng)
    plans["random"] = (rand, _moved(rand), None)
    agree = row_agreements(demo, p.candidates)
    best = p.candidates[int(np.argmax([np.mean(a) if a else 1.0 for a in agree]))]
    oracle = tuple((e.kind, e.index) for e in best)
    plans["hlp_oracle"] = (oracle, _moved(oracle), None)
    if learned is not None:
        opts = learned.options
        agree = element_agreements(demo, opts.rows)
        if selector.wide:
            index = tuple(int(np.argmax(a)) for a in agree)
        else:
            per_path = [
                np.mean([agree[r][i] for r, i in enumerate(path)]) if path else 1.0
                for path in opts.paper_paths
            ]
            index = opts.paper_paths[int(np.argmax(per_path))]
        oracle = tuple((e.kind, e.index) for e in opts.path(index))
        plans["hlp_oracle_options"] = (oracle, _moved(oracle), None)
    return plans


def _row(demo: TestDemo, mode: str, fold: int, method: str, choices: Choices, moved,
         planned: Plan | None, seconds: float, q) -> dict:  # fmt: skip
    """One (trial, method) row of the evaluation: the plan scored against the person."""
    scored = score(demo, choices, moved)
    row = {
        "participant": demo.participant,
        "trial": demo.trial,
        "mode": mode,
        "block": demo.block,
        "fold": fold,
        "method": method,
        "rows": len(demo.choices),
        "human": " > ".join(_label(demo.scene, *c) for c in demo.choices),
        "plan": " > ".join(_label(demo.scene, *c) for c in choices),
        **{k: v for k, v in scored.items() if not k.startswith("_")},
    }
    if planned is not None:
        row |= {
            "candidate_paths": planned.candidate_paths,
            "collision": planned.collision,
            "ood_rows": len(planned.ood_rows),
            "plan_seconds": seconds,
        }
    if demo.human is not None:
        row |= (
            _two_row_columns(demo, planned, q, scored)
            if planned
            else {
                "s_hlp": scored["s_hlp"],
                "s_hlp_paper": scored["s_hlp"],
                "interaction": demo.interaction,
            }
        )
    return row


def evaluate_fold(
    ingest_dir: str,
    seg_dir: str,
    models_dir: str,
    mode: str,
    fold: int,
    participants: list[str],
    selectors_dir: str | None = None,
    training: list[str] | None = None,
    seed: int = 1,
    on_learned: Callable[[TestDemo, Plan, LearnedSelector], None] | None = None,
    only: frozenset[tuple[str, int]] | None = None,
) -> list[dict]:
    """Per (trial, method) results of one mode and fold (module docstring). The learned
    selection needs this fold's selector in `selectors_dir`; the majority baseline the
    fold's `training` participants; the baselines are scored in the modes that score by the
    paper's E_n. `on_learned(demo, plan, selector)` sees every plan of the learned
    selection (the calibration's candidates are read from them). `only`: plan just these
    (participant, trial) demos."""
    q = quirks(mode)
    folder = Path(models_dir) / mode / f"fold_{fold}"
    models = TrainedModels(folder, mode, fold, participants, inputs=Path(seg_dir) / mode)
    selector = _selector(selectors_dir, mode, fold, participants)
    if selector is not None:
        selector.check_pairs_with(models)
    others = majority_choices(ingest_dir, seg_dir, mode, training) if training else {}
    out = []
    for demo in test_demos(ingest_dir, seg_dir, mode, participants):
        if only is not None and (demo.participant, demo.trial) not in only:
            continue
        # Both selections plan from one `prepare` of the scene; each one's plan_seconds
        # counts that shared part, as if it had planned alone.
        t0 = time.perf_counter()
        prepared = prepare(demo.scene, models, q)
        shared = time.perf_counter() - t0
        p = plan(demo.scene, models, demo.lengths, demo.config, demo.joints, q, prepared=prepared)
        seconds = {"hlp": time.perf_counter() - t0}
        plans: Planned = {"hlp": (_choices_of(p), set(p.moved), p)}
        learned = None
        if selector is not None:
            t0 = time.perf_counter()
            learned = plan(demo.scene, models, demo.lengths, demo.config, demo.joints, q,
                           selector=selector, prepared=prepared)  # fmt: skip
            seconds["hlp_learned"] = shared + time.perf_counter() - t0
            plans["hlp_learned"] = (_choices_of(learned), set(learned.moved), learned)
            if on_learned is not None:
                on_learned(demo, learned, selector)
        if q.paper_metric:
            rng = np.random.default_rng([seed, fold, int(demo.participant[4:]), demo.trial])
            plans |= _baselines(demo, p, learned, selector, others, rng, q)
        for method, (choices, moved, planned) in plans.items():
            timing = seconds.get(method, seconds["hlp"])
            out.append(_row(demo, mode, fold, method, choices, moved, planned, timing, q))
    return out


def planned_candidates(ingest_dir, seg_dir, mode: str, participants, models, exclude=frozenset()):
    """(demo, plan, per row per element agreement with the person) for every segmented demo
    of `participants` but those in `exclude` ((participant, trial)), planned by `models` with
    the paper's rule and every element of every row described (`plan.options`: what a
    selection chooses among)."""
    q = quirks(mode)
    for demo in test_demos(ingest_dir, seg_dir, mode, participants):
        if (demo.participant, demo.trial) in exclude:
            continue
        p = plan(demo.scene, models, demo.lengths, demo.config, demo.joints, q, describe=True)
        yield demo, p, element_agreements(demo, p.options.rows)
