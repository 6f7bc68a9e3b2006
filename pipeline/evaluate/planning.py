"""Plan every segmented demo of a fold's test participants and score it against the human."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pyarrow.compute as pc

from pipeline import schemas, tables
from pipeline.core import metric as M
from pipeline.core.modes import quirks
from pipeline.core.planner import plan
from pipeline.segmented import human_of, segmented_demos, start_state
from pipeline.train.adapter import TrainedModels
from pipeline.train.selector import FILE as SELECTOR_FILE
from pipeline.train.selector import LearnedSelector


def evaluate_fold(
    ingest_dir: str,
    seg_dir: str,
    models_dir: str,
    mode: str,
    fold: int,
    participants: list[str],
    selectors_dir: str | None = None,
) -> list[dict]:
    """Per-trial results of one mode and fold: the paper's least-collision selection
    (method `hlp`) and, when `selectors_dir` holds this fold's selector, the learned one
    (method `hlp_learned`)."""
    q = quirks(mode)
    models = TrainedModels(Path(models_dir) / mode / f"fold_{fold}", mode)
    selector = None
    if selectors_dir is not None:
        folder = Path(selectors_dir) / mode / f"fold_{fold}"
        if (folder / SELECTOR_FILE).exists():
            selector = LearnedSelector(folder, mode)
    keypoints = tables.read(Path(seg_dir) / mode / "keypoints.parquet", schemas.KEYPOINTS)
    out = []
    for p in participants:
        kp = keypoints.filter(pc.equal(keypoints["participant"], p)).to_pylist()
        for demo, row in segmented_demos(ingest_dir, seg_dir, mode, p):
            scene = demo.inp.scene
            lengths, config, joints = start_state(demo.inp, row)
            human = human_of(row, scene)
            human_cfg = np.array(
                [
                    [k["theta_sh"], k["theta_el"]]
                    for k in kp
                    if k["trial"] == demo.trial and k["k"] > 0
                ]
            )
            for method, chooser in (("hlp", None), ("hlp_learned", selector)):
                if method == "hlp_learned" and selector is None:
                    continue
                t0 = time.perf_counter()
                result = plan(scene, models, lengths, config, joints, q, selector=chooser)
                seconds = time.perf_counter() - t0
                out.append(
                    {
                        "participant": p,
                        "trial": demo.trial,
                        "mode": mode,
                        "block": "structured",
                        "method": method,
                        "rows": 2,
                        "fold": fold,
                        "interaction": row["interaction"],
                        **_scored(result, human, scene, human_cfg, q),
                        "plan_seconds": seconds,
                    }
                )
    return out


def _scored(result, human: M.Human, scene, human_cfg: np.ndarray, q) -> dict:
    """One plan against the person: decisions, elements, D_n, E_n, s_HLP in both
    definitions, learner accuracies, the arm's configuration error."""
    chosen = tuple(e.index for e in result.elements)
    paper = M.score_elements(human, result.decisions, chosen)
    ref = M.score_reference(
        human,
        result.decisions,
        result.gap_labels,
        result.object_labels,
        scene.gap_row,
        scene.obstacle_row,
    )
    used = paper if q.paper_metric else ref
    plan_cfg = np.array([s.config for s in result.steps])
    match = result.decisions == human.decisions and len(plan_cfg) == len(human_cfg)
    return {
        "human_row1": human.decisions[0],
        "human_row2": human.decisions[1],
        "plan_row1": result.decisions[0],
        "plan_row2": result.decisions[1],
        "human_element1": human.elements[0],
        "human_element2": human.elements[1],
        "plan_element1": chosen[0],
        "plan_element2": chosen[1],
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
        "gap_correct": int((result.gap_labels == human.gap_flags).sum()),
        "gaps": len(human.gap_flags),
        "object_correct": int((result.object_labels == human.object_flags).sum()),
        "objects": len(human.object_flags),
        "config_sq_error_sh": float(((plan_cfg - human_cfg)[:, 0] ** 2).sum()) if match else None,
        "config_sq_error_el": float(((plan_cfg - human_cfg)[:, 1] ** 2).sum()) if match else None,
        "config_count": len(human_cfg) if match else 0,
        "candidate_paths": result.candidate_paths,
        "collision": result.collision,
    }


def planned_candidates(ingest_dir, seg_dir, mode: str, participants, models):
    """(participant, trial, plan, each candidate's s_HLP against the person: the paper's
    element definition) for every segmented demo of `participants`, planned by `models`
    with the paper's rule (the candidates do not depend on the selection)."""
    q = quirks(mode)
    for p in participants:
        for demo, row in segmented_demos(ingest_dir, seg_dir, mode, p):
            scene = demo.inp.scene
            lengths, config, joints = start_state(demo.inp, row)
            result = plan(scene, models, lengths, config, joints, q)
            human = human_of(row, scene)
            s_hlp = [
                M.score_elements(human, (e1.kind, e2.kind), (e1.index, e2.index)).s_hlp
                for e1, e2 in result.candidates
            ]
            yield p, demo.trial, result, s_hlp
