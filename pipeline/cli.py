"""The `hlp` command: one subcommand per stage. Parses, loads params, calls the stage.

A user's mistake (a bad argument, params key, input file or output folder) ends with one
line naming what is wrong and exit status 2; Ctrl-C with 130, SIGTERM with 143, the stage's
worker processes stopped first; a full disk or a file-size limit with one line and 1 (the
previous output intact); a closed stdout quietly with 141.
"""

from __future__ import annotations

import argparse
import errno
import functools
import json
import os
import signal
import sys
import time

from pipeline.errors import HlpError, ParamsError
from pipeline.params import (
    CurveParams,
    DataParams,
    DeployParams,
    EvaluateParams,
    HeldoutParams,
    IngestParams,
    SegmentParams,
    SelectParams,
    TrainParams,
    read,
)


def _ingest(args: argparse.Namespace) -> int:
    from pipeline.ingest.run import run

    params = read(IngestParams, args.params, _workers(args))
    sources = args.source or read(DataParams, args.params).sources
    t0 = time.perf_counter()
    report = run(params, sources, args.out, rrd_path=args.rrd, quiet=args.quiet)
    elapsed = time.perf_counter() - t0
    print(
        f"ingest: {report['trials_found']} trials found, {report['trials_ok']} ok, "
        f"{report['trials_quarantined']} quarantined "
        f"{json.dumps(report['quarantined_by_reason'])}; "
        f"{report['structured_success_ok']} structured successes; "
        f"{report['frames_written']} frames; {elapsed:.1f} s",
        file=sys.stderr,
    )
    return 0


def _segment(args: argparse.Namespace) -> int:
    from pipeline.segment.run import run

    params = read(SegmentParams, args.params, _workers(args))
    t0 = time.perf_counter()
    report = run(params, args.inp, args.out, quiet=args.quiet)
    if args.rrd:
        from pipeline.segment.view import save_segment_recording

        save_segment_recording(args.inp, params.rerun_demos, params.rerun_mode, args.rrd)
    for mode, r in report["modes"].items():
        demos = r["segmented"] + r["rejected"]
        print(
            f"segment [{mode}]: {demos} demos, {r['segmented']} segmented, "
            f"{r['rejected']} rejected {json.dumps(r.get('rejected_by_reason', {}))}",
            file=sys.stderr,
        )
    print(f"segment: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def _workers(args: argparse.Namespace) -> dict:
    """The --workers override, if given."""
    return {} if getattr(args, "workers", None) is None else {"workers": args.workers}


def _train(args: argparse.Namespace) -> int:
    from pipeline.train.run import run

    params = read(TrainParams, args.params, _workers(args))
    modes = read(SegmentParams, args.params).modes
    t0 = time.perf_counter()
    report = run(params, args.inp, args.out, modes, quiet=args.quiet)
    if args.rrd:
        from pipeline.train.run import TABLES
        from pipeline.train.view import save_recording

        save_recording(args.rrd, args.out, args.inp, modes, TABLES)
    for mode, folds in report["modes"].items():
        for fold, learners in folds.items():
            v = {
                k: round(x["validation"].get("total", x["validation"].get("rmse")), 3)
                for k, x in learners.items()
            }
            print(f"train [{mode} {fold}]: validation {json.dumps(v)}", file=sys.stderr)
    print(f"train: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def _select(args: argparse.Namespace) -> int:
    from pipeline.select.run import run

    params = read(SelectParams, args.params, _workers(args))
    train = read(TrainParams, args.params)
    t0 = time.perf_counter()
    report = run(params, train, args.ingest, args.segmented, args.models, args.out, args.quiet)
    for mode, folds in report["modes"].items():
        for fold, v in folds.items():
            print(
                f"select [{mode} {fold}]: inner-group s_HLP learned {v['s_hlp_chosen']:.3f}, "
                f"least collision {v['s_hlp_least_collision']:.3f}, "
                f"oracle {v['s_hlp_oracle']:.3f} over {v['trials']} trials",
                file=sys.stderr,
            )
    print(f"select: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def _heldout(args: argparse.Namespace) -> int:
    from pipeline.heldout.run import run

    params = read(HeldoutParams, args.params, _workers(args))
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


def _results(args: argparse.Namespace) -> int:
    from pipeline import results

    path = results.write(args.root, args.out)
    print(f"results: {path} written from the reports under {args.root}", file=sys.stderr)
    return 0


def _curve(args: argparse.Namespace) -> int:
    from pipeline.curve.run import run

    params = read(CurveParams, args.params, _workers(args))
    train, select = read(TrainParams, args.params), read(SelectParams, args.params)
    t0 = time.perf_counter()
    report = run(
        params,
        train,
        select,
        args.ingest,
        args.segmented,
        args.models,
        args.out,
        args.reports,
        args.quiet,
        args.selectors,
    )
    for p in report["points"]:
        print(
            f"curve [{report['mode']} {p['selection']}]: {p['size']} training participants, "
            f"s_HLP {p['mean']:.3f} over {p['count']} draws",
            file=sys.stderr,
        )
    print(f"curve: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from pipeline.evaluate.run import run

    modes = read(SegmentParams, args.params).modes
    params = read(EvaluateParams, args.params, _workers(args))
    t0 = time.perf_counter()
    report = run(
        args.ingest,
        args.segmented,
        args.models,
        args.out,
        args.reports,
        modes,
        params,
        quiet=args.quiet,
        selectors_dir=args.selectors,
        heldout_json=args.heldout,
    )
    if args.rrd:
        from pipeline.evaluate.view import save_recording

        save_recording(
            args.rrd, args.ingest, args.segmented, args.models, modes[0], params.rerun_trials
        )
    for mode, r in report.get("modes", {}).items():
        for name, t in (("", r["table1"]), (" learned selection", r.get("learned_selection"))):
            if t:
                print(
                    f"evaluate [{mode}{name}]: "
                    + ", ".join(f"{k} {v['mean']:.3f}±{v['std']:.3f}" for k, v in t.items()),
                    file=sys.stderr,
                )
    for block, entry in report.get("generalisation", {}).get("blocks", {}).items():
        m = entry["methods"]
        print(
            f"evaluate [general {block}]: planned {m['hlp']['planned']}/{entry['trials']}, "
            + ", ".join(
                f"{name} s_HLP {r['s_hlp']:.3f} exact {r['exact']:.3f}"
                for name, r in m.items()
                if r["s_hlp"] is not None
            ),
            file=sys.stderr,
        )
    print(f"evaluate: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


def _deploy(args: argparse.Namespace) -> int:
    from pipeline.deploy import run as deploy

    if args.report_only:
        if not args.records:
            raise ParamsError("--report-only needs --records FILE (a deploy run's runs.parquet)")
        report = deploy.report_only(args.records, args.reports)
        print(f"deploy: reports of {args.records} written to {args.reports}", file=sys.stderr)
        return 0
    overrides = _workers(args)
    for name in ("scenes", "seeds", "ray_address"):
        if getattr(args, name) is not None:
            overrides[name] = getattr(args, name)
    if args.conditions:
        overrides["conditions"] = tuple(args.conditions)
    params = read(DeployParams, args.params, overrides)
    report = deploy.run(
        args.models,
        args.out,
        args.reports,
        params,
        rrd=args.rrd,
        quiet=args.quiet,
        cache_dir=args.cache,
        records=args.records,
    )
    for condition, methods in report["table"].items():
        print(
            f"deploy [{condition}]: "
            + ", ".join(
                f"{m} clean {r['clean_success_rate']:.0%} (strict {r['strict_success_rate']:.0%},"
                f" success {r['success_rate']:.0%})"
                for m, r in methods.items()
            ),
            file=sys.stderr,
        )
    for name, check in report["power"].items():
        print(f"deploy power [{name}]: {check['summary']}", file=sys.stderr)
    sweep = report["sweep"]
    print(
        f"deploy: {sweep['ran']} runs, {sweep['cached']} from the cache; {report['seconds']:.1f} s",
        file=sys.stderr,
    )
    return 0


def _plan(args: argparse.Namespace) -> int:
    from pipeline.plan.scene_file import plan_scene_file

    print(
        json.dumps(
            plan_scene_file(
                args.scene, args.models or f"models/{args.mode}/fold_0", args.mode, args.selector
            ),
            indent=2,
            allow_nan=False,
        )
    )
    return 0


def _view(args: argparse.Namespace) -> int:
    from pipeline.segment.view import demo_view, parse_trial, save_demos, show_demos

    view = demo_view(args.inp, args.participant, parse_trial(args.trial), args.mode)
    if args.save:
        save_demos(args.save, [view])
        print(f"view: saved {args.save}", file=sys.stderr)
    else:
        show_demos([view])
    return 0


def _export(args: argparse.Namespace) -> int:
    from pipeline.export.lerobot import export
    from pipeline.splits import read_splits

    splits = read_splits(args.splits)[0] if args.splits else None
    t0 = time.perf_counter()
    summary = export(args.inp, args.out, splits, workers=args.workers, quiet=args.quiet)
    print(
        f"export {args.format}: {summary.episodes} episodes, {summary.frames} frames, "
        f"{summary.tasks} tasks in {summary.files} data files to {args.out}; "
        f"{time.perf_counter() - t0:.1f} s",
        file=sys.stderr,
    )
    return 0


def _check_mcap(args: argparse.Namespace) -> int:
    from pathlib import Path

    from pipeline.errors import SourceError
    from pipeline.mcap_check import check_task
    from pipeline.parallel import run_tasks

    files = []
    for path in map(Path, args.paths):
        if not path.exists():
            raise SourceError(f"{path} does not exist; expected an .mcap file or a folder of them")
        files += sorted(path.rglob("*.mcap")) if path.is_dir() else [path]
    if not files:
        raise SourceError(f"no .mcap files under {' '.join(args.paths)}")
    jobs = [(str(f), 1 if i < args.full else args.every) for i, f in enumerate(files)]
    bad = messages = 0
    for (path, _), (n, problems) in run_tasks(
        check_task, jobs, workers=args.workers, desc="check-mcap", unit="file", quiet=args.quiet
    ):
        messages += n
        bad += bool(problems)
        for problem in problems[:20]:
            print(f"{path}: {problem}")
    print(
        f"check-mcap: {len(files) - bad} of {len(files)} files ({messages} messages) read as "
        "Foxglove reads them" + (f"; {bad} with problems" if bad else ""),
        file=sys.stderr,
    )
    return 1 if bad else 0


def _check(args: argparse.Namespace) -> int:
    from pathlib import Path

    from pipeline.check import check

    rows = check(args.against, args.tolerance, Path(args.repo))
    differ = [r for r in rows if not r["holds"]]
    for r in differ if not args.all else rows:
        diff = f"{r['diff']:.4g}" if isinstance(r["diff"], float) else (r["diff"] or "")
        state = "ok" if r["holds"] else "DIFFERS"
        print(f"{state:7} {r['file']}: {r['key']}: committed {r['committed']}, "
              f"reproduced {r['reproduced']} {diff}")  # fmt: skip
    print(
        f"check: {len(rows) - len(differ)} of {len(rows)} headline numbers within "
        f"{args.tolerance} of {args.against}" + (f"; {len(differ)} differ" if differ else ""),
        file=sys.stderr,
    )
    return 1 if differ else 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hlp", description="Human-like planning pipeline (Hasan et al., ICRA 2020)."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser = functools.partial(  # every subcommand's --help shows the defaults
        sub.add_parser, formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )

    p = sub.add_parser("ingest", help="raw VR dataset (zip or folder) -> validated tables")
    p.add_argument(
        "--source",
        action="append",
        default=None,
        help="dataset zip or unpacked folder; repeat it for a dataset in parts "
        "(default: params data.source)",
    )
    p.add_argument("--out", required=True, help="output folder (replaced atomically)")
    p.add_argument("--rrd", default=None, help="write a rerun recording of selected trials")
    p.add_argument("--params", default="params.yaml", help="params file (section 'ingest')")
    p.add_argument("--workers", type=int, default=None, help="override ingest.workers")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_ingest)

    p = sub.add_parser("segment", help="demonstrations -> keypoints and learner examples")
    p.add_argument("--in", dest="inp", required=True, help="ingest output folder")
    p.add_argument("--out", required=True, help="output folder (replaced atomically)")
    p.add_argument("--rrd", default=None, help="write a rerun recording of selected demos")
    p.add_argument("--params", default="params.yaml", help="params file (section 'segment')")
    p.add_argument("--workers", type=int, default=None, help="override segment.workers")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_segment)

    p = sub.add_parser("train", help="segment examples -> the five learners per mode and fold")
    p.add_argument("--in", dest="inp", required=True, help="segment output folder")
    p.add_argument("--out", required=True, help="models folder (replaced atomically)")
    p.add_argument("--rrd", default=None, help="write logs/train.rrd (scores, features)")
    p.add_argument("--params", default="params.yaml", help="params file (sections train, segment)")
    p.add_argument("--workers", type=int, default=None, help="override train.workers")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_train)

    p = sub.add_parser("select", help="the learned path selector per mode and fold")
    p.add_argument("--ingest", default="data/ingested", help="ingest output folder")
    p.add_argument("--segmented", default="data/segmented", help="segment output folder")
    p.add_argument("--models", default="models", help="train output folder (its splits)")
    p.add_argument("--out", default="selectors", help="selectors folder (replaced atomically)")
    p.add_argument("--params", default="params.yaml", help="params file (sections select, train)")
    p.add_argument("--workers", type=int, default=None, help="override select.workers")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_select)

    p = sub.add_parser("heldout", help="the planner on scenes nobody in its training did")
    p.add_argument("--ingest", default="data/ingested", help="ingest output folder")
    p.add_argument("--segmented", default="data/segmented", help="segment output folder")
    p.add_argument("--out", default="data/heldout", help="its learners, selectors and trials")
    p.add_argument("--reports", default="reports", help="where scene_heldout.* go")
    p.add_argument("--params", default="params.yaml", help="params file")
    p.add_argument("--workers", type=int, default=None, help="worker processes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_heldout)

    p = sub.add_parser("results", help="docs/results.md from the committed reports")
    p.add_argument("--root", default=".", help="the repository holding reports/ and data/")
    p.add_argument("--out", default="docs/results.md", help="where the page goes")
    p.set_defaults(func=_results)

    p = sub.add_parser("curve", help="s_HLP on unseen participants against training size")
    p.add_argument("--ingest", default="data/ingested", help="ingest output folder")
    p.add_argument("--segmented", default="data/segmented", help="segment output folder")
    p.add_argument("--models", default="models", help="train output folder (its splits)")
    p.add_argument(
        "--selectors",
        default=None,
        help="select output folder: a point of a whole fold uses its learners and selector",
    )
    p.add_argument("--out", default="data/curve", help="points folder (replaced atomically)")
    p.add_argument("--reports", default="reports", help="where learning_curve.* go")
    p.add_argument(
        "--params", default="params.yaml", help="params file (sections curve, select, train)"
    )
    p.add_argument("--workers", type=int, default=None, help="override curve.workers")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_curve)

    p = sub.add_parser("evaluate", help="plan held-out participants' demos, Table I")
    p.add_argument("--ingest", default="data/ingested", help="ingest output folder")
    p.add_argument("--segmented", default="data/segmented", help="segment output folder")
    p.add_argument("--models", default="models", help="train output folder")
    p.add_argument("--out", default="data/evaluated", help="per-trial results folder")
    p.add_argument("--reports", default="reports", help="where table1.json/.md and plots go")
    p.add_argument(
        "--selectors",
        default=None,
        help="select output folder: Table I also with the learned selection",
    )
    p.add_argument("--rrd", default=None, help="write logs/evaluate.rrd (4 test trials)")
    p.add_argument(
        "--heldout", default=None,
        help="the heldout stage's scene_heldout.json: its section in Table I and the baselines",
    )  # fmt: skip
    p.add_argument("--params", default="params.yaml", help="params file")
    p.add_argument("--workers", type=int, default=None, help="worker processes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_evaluate)

    p = sub.add_parser("deploy", help="HLP vs STO on seeded MuJoCo robot scenes, Tables II-III")
    p.add_argument("--models", default="models", help="train output folder")
    p.add_argument("--out", default="data/deployed", help="the runs' records folder")
    p.add_argument("--reports", default="reports", help="where robot.json/.md go")
    p.add_argument("--rrd", default=None, help="write logs/deploy.rrd (deploy.rerun_scenes)")
    p.add_argument("--params", default="params.yaml", help="params file (section 'deploy')")
    p.add_argument("--scenes", type=int, default=None, help="override deploy.scenes")
    p.add_argument("--seeds", type=int, default=None, help="override deploy.seeds")
    p.add_argument("--conditions", nargs="+", default=None, help="override deploy.conditions")
    p.add_argument("--workers", type=int, default=None, help="override deploy.workers (0: no Ray)")
    p.add_argument(
        "--ray-address", default=None, help="run on this Ray cluster (override deploy.ray_address)"
    )
    p.add_argument(
        "--cache", default="data/deploy_cache", help="finished runs, reused by later sweeps"
    )
    p.add_argument(
        "--records", default=None,
        help="also write the runs' records here (with --report-only: read them from here)",
    )  # fmt: skip
    p.add_argument(
        "--report-only", action="store_true",
        help="rewrite the reports from --records alone, simulating nothing",
    )  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_deploy)

    p = sub.add_parser("plan", help="print the HLP plan of one scene (JSON) as JSON")
    p.add_argument("scene", help="scene file, see docs/scene-format.md")
    p.add_argument(
        "--models", default=None, help="a fold's model folder (default: models/<mode>/fold_0)"
    )
    p.add_argument(
        "--mode",
        default="reference",
        help="reference | corrected (the lab's two rows) | general (any layout)",
    )
    p.add_argument(
        "--selector",
        default=None,
        help="a fold's selector folder (e.g. selectors/corrected/fold_0): the learned "
        "selection instead of the paper's least-collision rule",
    )
    p.set_defaults(func=_plan)

    p = sub.add_parser("check", help="this run's headline numbers against the committed ones")
    p.add_argument("--against", default="HEAD", help="a git revision, or a folder holding reports/")
    p.add_argument(
        "--tolerance", type=float, default=0.001, help="absolute, for non-integer numbers"
    )
    p.add_argument("--repo", default=".", help="the checkout whose reports are compared")
    p.add_argument(
        "--all", action="store_true", help="print every number, not only those that differ"
    )
    p.set_defaults(func=_check)

    p = sub.add_parser("export", help="the ingested trials in another tool's format")
    p.add_argument("format", choices=["lerobot"], help="lerobot: a LeRobot v3.0 dataset")
    p.add_argument("--in", dest="inp", default="data/ingested", help="ingest output folder")
    p.add_argument("--out", required=True, help="output folder (replaced atomically)")
    p.add_argument(
        "--splits",
        default=None,
        help="a train output folder (e.g. models): its cross-participant folds per episode",
    )
    p.add_argument("--workers", type=int, default=2, help="participants written at once")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_export)

    p = sub.add_parser("check-mcap", help="MCAP files (or folders of them) read as Foxglove does")
    p.add_argument("paths", nargs="+", help="files or folders")
    p.add_argument(
        "--every", type=int, default=50, help="validate every n-th message after --full files"
    )
    p.add_argument("--full", type=int, default=3, help="files whose every message is validated")
    p.add_argument("--workers", type=int, default=2, help="files checked at once")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_check_mcap)

    p = sub.add_parser("view", help="open (or --save) a rerun recording of one segmented demo")
    p.add_argument("participant", help="e.g. sub_01")
    p.add_argument("trial", help="e.g. 25 or T025")
    p.add_argument("--in", dest="inp", default="data/ingested", help="ingest output folder")
    p.add_argument(
        "--mode",
        default="reference",
        help="reference | corrected (structured trials) | general (any block, found rows)",
    )
    p.add_argument("--save", default=None, help="write FILE.rrd instead of opening a viewer")
    p.set_defaults(func=_view)
    return parser


def _check_outputs(args: argparse.Namespace) -> None:
    """Files and folders a stage writes besides --out, checked before any work."""
    from pipeline.atomic import check_file, check_folder

    if getattr(args, "rrd", None):
        check_file(args.rrd, "--rrd")
    if getattr(args, "save", None):
        check_file(args.save, "--save")
    if getattr(args, "reports", None):
        check_folder(args.reports, "--reports")


# Per command, the options that name an input folder and the stage whose output it must be
# (None: any non-empty folder, e.g. one fold's models).
_INPUTS = {
    "segment": (("inp", "--in", "ingest"),),
    "train": (("inp", "--in", "segment"),),
    "select": (("ingest", "--ingest", "ingest"), ("segmented", "--segmented", "segment"),
               ("models", "--models", "train")),
    "heldout": (("ingest", "--ingest", "ingest"), ("segmented", "--segmented", "segment")),
    "curve": (("ingest", "--ingest", "ingest"), ("segmented", "--segmented", "segment"),
              ("models", "--models", "train"), ("selectors", "--selectors", "select")),
    "evaluate": (("ingest", "--ingest", "ingest"), ("segmented", "--segmented", "segment"),
                 ("models", "--models", "train"), ("selectors", "--selectors", "select")),
    "plan": (("models", "--models", None), ("selector", "--selector", None)),
    "view": (("inp", "--in", "ingest"),),
    "export": (("inp", "--in", "ingest"), ("splits", "--splits", "train")),
}  # fmt: skip


def _check_inputs(args: argparse.Namespace) -> None:
    """Every input folder named (or defaulted) exists, is not empty, and is the output of
    the stage that makes it."""
    from pipeline.inputs import input_folder

    for attr, option, stage in _INPUTS.get(args.command, ()):
        value = getattr(args, attr, None)
        if value is not None:
            input_folder(value, option, stage)


_FULL = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)  # a full disk, a file-size or quota limit


def _limit(exc: OSError) -> int | None:
    """The errno of a full disk or a size limit (Python's, or in pyarrow's message)."""
    if exc.errno in _FULL:
        return exc.errno
    text = str(exc)
    return next((e for e in _FULL if f"errno {e}]" in text or os.strerror(e) in text), None)


def _terminate(signum, frame):
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _terminate)  # SystemExit unwinds the pools
    try:
        _check_inputs(args)
        _check_outputs(args)
        return args.func(args)
    except HlpError as exc:
        print(f"hlp {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"hlp {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `hlp plan ... | head`: the reader has gone; end quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except OSError as exc:
        code = _limit(exc)
        if code is None:
            raise
        where = f" writing {exc.filename}" if exc.filename else ""
        print(
            f"hlp {args.command}: {os.strerror(code).lower()}{where}; "
            "the previous output is intact",
            file=sys.stderr,
        )
        return 1
    except SystemExit as exc:
        if exc.code == 128 + signal.SIGTERM:
            print(f"hlp {args.command}: terminated", file=sys.stderr)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
