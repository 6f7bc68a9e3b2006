"""The scene-held-out stage (`hlp heldout`): the learned planner on scenes nobody in its
training did, against the people's own agreement on them (protocol.py).

Per fold, on a process pool: the five learners by the train stage's recipe and the learned
selector by the select stage's (its inner groups too), every one of them on the fold's
training participants without any demo of the fold's held-out scenes; then the fold's test
participants' demos of those scenes, planned and scored by the evaluation's own harness
(`evaluate.planning.evaluate_fold`: the paper's rule, the learned selection, the line rule,
random). Each test trial gets its ceiling from everyone else who did its scene.

Outputs: <out>/models/<mode>/fold_<k>, <out>/selectors/<mode>/fold_<k>, <out>/trials.parquet
(a row per test trial and method, its scene and ceiling), <out>/folds.json; the reports
(`report.py`): reports/scene_heldout.json, .md, .csv (a DVC plot) and .png.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pandas as pd

from pipeline import parallel
from pipeline.atomic import atomic_dir, claims
from pipeline.heldout import protocol, report
from pipeline.learning import selector as S
from pipeline.learning.fold import train_fold
from pipeline.paramfile import overrides, read
from pipeline.params import HeldoutParams, SelectParams, TrainParams
from pipeline.plan.candidates import group_candidates, write_candidates
from pipeline.plan.demos import test_demos, unmirror
from pipeline.plan.harness import evaluate_fold

STREAM = (1,)  # the protocol's random streams (train.fold.fold_seed), apart from train's


def shared_choices(ingest_dir, seg_dir, mode: str) -> tuple[dict, dict[str, tuple]]:
    """({shared scene: {participant: (trial, unmirrored choices)}} of every segmented demo of
    the shared structured scenes (ingest's `shared_trial`, named by `trial_name`), {shared
    scene: its scene key})."""
    trials = pd.read_parquet(
        Path(ingest_dir) / "trials.parquet",
        columns=["participant", "trial", "block", "shared_trial", "trial_name"],
    )
    shared = trials[(trials["block"] == "structured") & trials["shared_trial"]]
    names = {(r.participant, int(r.trial)): r.trial_name for r in shared.itertuples()}
    people = sorted(set(shared["participant"]))
    out: dict[str, dict[str, tuple]] = {}
    keys: dict[str, tuple] = {}
    for demo in test_demos(ingest_dir, seg_dir, mode, people):
        name = names.get((demo.participant, demo.trial))
        if name is not None:
            choices = unmirror(demo.scene, demo.choices, demo.mirrored)
            out.setdefault(name, {})[demo.participant] = (demo.trial, choices)
            keys.setdefault(name, demo.scene_key)
    return out, keys


def held_demos(scenes: dict[str, dict[str, tuple]], fold: protocol.Fold) -> frozenset:
    """(participant, trial) of everyone's demos of the fold's held-out scenes."""
    return frozenset((p, trial) for s in fold.scenes for p, (trial, _) in scenes.get(s, {}).items())


def _train(seg_dir, out, mode, fold, people, train: TrainParams, exclude) -> str:
    train_fold(seg_dir, out, mode, fold, people, train, exclude=exclude, stream=STREAM)
    return out


def _evaluate(ingest_dir, seg_dir, out, mode, fold, people, only, seed) -> list[dict]:
    return evaluate_fold(
        ingest_dir, seg_dir, str(Path(out) / "models"), mode, fold, people,
        selectors_dir=str(Path(out) / "selectors"), seed=seed, only=only,
    )  # fmt: skip


def _selectors(tmp: Path, dirs, mode, folds, training, held, train, select, workers, quiet):
    """Every fold's learned selector, from inner groups of its training people planned by
    learners trained without the group and without the fold's held-out scenes."""
    groups = {
        f.index: S.inner_groups(training[f.index], select.inner_groups, select.seed, f.index)
        for f in folds
    }
    jobs = [
        (
            *dirs,
            mode,
            f.index,
            g,
            inner,
            rest,
            train,
            select.inner_mc_splits,
            held[f.index],
            STREAM,
        )
        for f in folds
        for g, inner, rest in S.held_out(groups[f.index])
    ]
    rows: dict[int, tuple[list, list]] = {}
    for job, (elements, paths) in parallel.run_tasks(
        group_candidates, jobs, workers=workers, desc="heldout selector rows", unit="group",
        quiet=quiet,
    ):  # fmt: skip
        mine = rows.setdefault(job[3], ([], []))
        mine[0].extend(elements)
        mine[1].extend(paths)
    for k, (elements, paths) in sorted(rows.items()):
        folder = tmp / "selectors" / mode / f"fold_{k}"
        folder.mkdir(parents=True)
        write_candidates(folder, elements, paths)
        S.save(folder, mode, k, groups[k], select)


def _tested(held: dict, fold: protocol.Fold) -> frozenset:
    """The fold's test demos: its test people's demos of its held-out scenes."""
    return frozenset(d for d in held[fold.index] if d[0] in fold.participants)


@claims("heldout", out="out_dir", inputs=("ingest_dir", "seg_dir"))
def run(
    params: HeldoutParams,
    train: TrainParams,
    select: SelectParams,
    ingest_dir,
    seg_dir,
    out_dir,
    reports_dir,
    quiet: bool = False,
) -> dict:
    """Train, select, plan and score every fold; write the trials and the reports."""
    mode, dirs, workers = params.mode, (str(ingest_dir), str(seg_dir)), params.workers
    scenes, keys = shared_choices(*dirs, mode)
    people = sorted({p for s in scenes.values() for p in s})
    classes = protocol.scene_classes(keys)
    folds = protocol.folds(people, classes, params.folds, params.seed)
    held = {f.index: held_demos(scenes, f) for f in folds}
    training = {f.index: [p for p in people if p not in f.participants] for f in folds}
    with atomic_dir(out_dir, "heldout") as tmp:
        jobs = [
            (dirs[1], str(tmp / "models"), mode, f.index, training[f.index], train, held[f.index])
            for f in folds
        ]
        list(parallel.run_tasks(_train, jobs, workers=workers, desc="heldout learners",
                                unit="fold", quiet=quiet))  # fmt: skip
        _selectors(tmp, dirs, mode, folds, training, held, train, select, workers, quiet)
        jobs = [
            (*dirs, str(tmp), mode, f.index, list(f.participants), _tested(held, f), params.seed)
            for f in folds
        ]
        planned = []
        for _, part in parallel.run_tasks(
            _evaluate, jobs, workers=workers, desc="heldout plans", unit="fold", quiet=quiet
        ):
            planned += part
        trials = with_ceilings(pd.DataFrame(planned), scenes)
        trials.to_parquet(tmp / "trials.parquet", index=False)
        design = [
            {"fold": f.index, "participants": list(f.participants), "scenes": list(f.scenes),
             "training_participants": training[f.index], "held_out_demos": len(held[f.index])}
            for f in folds
        ]  # fmt: skip
        (tmp / "folds.json").write_text(json.dumps(design, indent=1) + "\n")
    mirrors = [list(c) for c in classes if len(c) > 1]
    result = report.build(trials, design, mode) | {"mirror_pairs": mirrors}
    report.write(result, trials, Path(reports_dir))
    return result


def with_ceilings(trials: pd.DataFrame, scenes: dict[str, dict[str, tuple]]) -> pd.DataFrame:
    """The planned trials with their scene's name and their ceiling (protocol.ceiling)."""
    name = {(p, trial): s for s, ps in scenes.items() for p, (trial, _) in ps.items()}
    ceilings = {}
    for (p, trial), s in name.items():
        c = protocol.ceiling(p, {q: choices for q, (_, choices) in scenes[s].items()})
        ceilings[(p, trial)] = c or {}
    keys = list(zip(trials["participant"], trials["trial"], strict=True))
    out = trials.assign(scene=[name[k] for k in keys])
    for column in ("loo_majority", "pairwise", "best_plan", "others"):
        out[column] = [ceilings[k].get(column) for k in keys]
    return out


def main(args) -> int:
    """`hlp` heldout: its options are declared in `pipeline/stages.py`."""
    params = read(HeldoutParams, args.params, overrides(args, "workers"))
    train, select = read(TrainParams, args.params), read(SelectParams, args.params)
    t0 = time.perf_counter()
    r = run(params, train, select, args.ingest, args.segmented, args.out, args.reports,
            args.quiet)  # fmt: skip
    text = ", ".join(f"{m} {v['s_hlp']:.3f}" for m, v in {**r["methods"], **r["ceiling"]}.items())
    gap = r["gap_closed"]
    print(
        f"heldout [{params.mode}]: {r['trials']} trials on {r['scenes']} scenes: {text}; "
        + (f"gap closed {gap:.2f}" if gap is not None else "no gap"),
        file=sys.stderr,
    )
    print(f"heldout: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0
