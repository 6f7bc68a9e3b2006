"""Every `hlp` command, declared once: its options, which of them name another stage's output
(checked before any work, and against dvc.yaml's deps by tests/test_dvc_deps.py), and the
function that runs it (`main(args) -> exit status`, in the command's own package). The CLI
(`cli.py`) is built from these declarations.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any

from pipeline.core.modes import MODES


@dataclasses.dataclass(frozen=True)
class Arg:
    """One option or positional argument (argparse's keywords in `options`); `input`: the
    stage whose output folder it names ('' for any non-empty folder, None: not an input)."""

    flags: tuple[str, ...]
    help: str
    options: dict[str, Any] = dataclasses.field(default_factory=dict)
    input: str | None = None

    @property
    def dest(self) -> str:
        return self.options.get("dest") or self.flags[0].lstrip("-").replace("-", "_")


@dataclasses.dataclass(frozen=True)
class Command:
    """One `hlp` subcommand; `main` names its function as 'module:function'."""

    name: str
    help: str
    main: str
    args: tuple[Arg, ...]

    def function(self):
        module, name = self.main.split(":")
        return getattr(importlib.import_module(module), name)

    def inputs(self) -> list[Arg]:
        return [a for a in self.args if a.input is not None]


def _arg(flags: str, help: str, input: str | None = None, **options) -> Arg:
    return Arg(tuple(flags.split()), help, options, input)


def _params(sections: str) -> Arg:
    return _arg("--params", f"params file (sections {sections})", default="params.yaml")


WORKERS = _arg("--workers", "override the section's workers", type=int, default=None)
QUIET = _arg("--quiet", "no progress bar", action="store_true")
INGEST = _arg("--ingest", "ingest output folder", "ingest", default="data/ingested")
SEGMENTED = _arg("--segmented", "segment output folder", "segment", default="data/segmented")
MODELS = _arg("--models", "train output folder", "train", default="models")

COMMANDS = (
    Command(
        "ingest",
        "raw VR dataset (zip or folder) -> validated tables",
        "pipeline.ingest.run:main",
        (
            _arg(
                "--source",
                "dataset zip or unpacked folder; repeat it for a dataset in parts "
                "(default: params data.source)",
                action="append",
                default=None,
            ),
            _arg("--out", "output folder (replaced atomically)", required=True),
            _arg("--rrd", "write a rerun recording of selected trials", default=None),
            _params("ingest, data"),
            WORKERS,
            QUIET,
        ),
    ),
    Command(
        "segment",
        "demonstrations -> keypoints and learner examples",
        "pipeline.segment.run:main",
        (
            _arg("--in", "ingest output folder", "ingest", dest="inp", required=True),
            _arg("--out", "output folder (replaced atomically)", required=True),
            _arg("--rrd", "write a rerun recording of selected demos", default=None),
            _params("segment"),
            WORKERS,
            QUIET,
        ),
    ),
    Command(
        "train",
        "segment examples -> the five learners per mode and fold",
        "pipeline.train.run:main",
        (
            _arg("--in", "segment output folder", "segment", dest="inp", required=True),
            _arg("--out", "models folder (replaced atomically)", required=True),
            _arg("--rrd", "write logs/train.rrd (scores, features)", default=None),
            _params("train, segment"),
            WORKERS,
            QUIET,
        ),
    ),
    Command(
        "select",
        "the learned path selector per mode and fold",
        "pipeline.select.run:main",
        (
            INGEST,
            SEGMENTED,
            MODELS,
            _arg("--out", "selectors folder (replaced atomically)", default="selectors"),
            _params("select, train"),
            WORKERS,
            QUIET,
        ),
    ),
    Command(
        "heldout",
        "the planner on scenes nobody in its training did",
        "pipeline.heldout.run:main",
        (
            INGEST,
            SEGMENTED,
            _arg("--out", "its learners, selectors and trials", default="data/heldout"),
            _arg("--reports", "where scene_heldout.* go", default="reports"),
            _params("heldout, select, train"),
            WORKERS,
            QUIET,
        ),
    ),
    Command(
        "curve",
        "s_HLP on unseen participants against training size",
        "pipeline.curve.run:main",
        (
            INGEST,
            SEGMENTED,
            MODELS,
            _arg(
                "--selectors",
                "select output folder: a point of a whole fold uses its learners and selector",
                "select",
                default=None,
            ),
            _arg("--out", "points folder (replaced atomically)", default="data/curve"),
            _arg("--reports", "where learning_curve.* go", default="reports"),
            _params("curve, select, train"),
            WORKERS,
            QUIET,
        ),
    ),
    Command(
        "evaluate",
        "plan held-out participants' demos, Table I",
        "pipeline.evaluate.run:main",
        (
            INGEST,
            SEGMENTED,
            MODELS,
            _arg("--out", "per-trial results folder", default="data/evaluated"),
            _arg("--reports", "where table1.json/.md and plots go", default="reports"),
            _arg(
                "--selectors",
                "select output folder: Table I also with the learned selection",
                "select",
                default=None,
            ),
            _arg(
                "--rrd", "write logs/evaluate.rrd (evaluate.rerun_trials test trials)", default=None
            ),
            _arg(
                "--heldout",
                "the heldout stage's scene_heldout.json: its section in Table I and the baselines",
                default=None,
            ),
            _params("evaluate, segment"),
            WORKERS,
            QUIET,
        ),
    ),
    Command(
        "deploy",
        "HLP, STO and the free corridor on MuJoCo robot scenes, Tables II-III",
        "pipeline.deploy.run:main",
        (
            _arg("--models", "train output folder", default="models"),
            _arg("--out", "the runs' records folder", default="data/deployed"),
            _arg("--reports", "where robot.json/.md go", default="reports"),
            _arg("--rrd", "write logs/deploy.rrd (deploy.rerun_scenes)", default=None),
            _params("deploy"),
            _arg("--scenes", "override deploy.scenes", type=int, default=None),
            _arg("--seeds", "override deploy.seeds", type=int, default=None),
            _arg("--conditions", "override deploy.conditions", nargs="+", default=None),
            _arg("--workers", "override deploy.workers (0: no Ray)", type=int, default=None),
            _arg(
                "--ray-address",
                "run on this Ray cluster (override deploy.ray_address)",
                default=None,
            ),
            _arg("--cache", "finished runs, reused by later sweeps", default="data/deploy_cache"),
            _arg(
                "--records",
                "also write the runs' records here (with --report-only: read them from here)",
                default=None,
            ),
            _arg(
                "--report-only",
                "rewrite the reports from --records alone, simulating nothing",
                action="store_true",
            ),
            QUIET,
        ),
    ),
    Command(
        "plan",
        "print the HLP plan of one scene (JSON) as JSON",
        "pipeline.plan.scene_file:main",
        (
            _arg("scene", "scene file, see docs/scene-format.md"),
            _arg(
                "--models",
                "a fold's model folder (default: models/<mode>/fold_0)",
                "",
                default=None,
            ),
            _arg(
                "--mode",
                "reference | corrected (the lab's two rows) | general (any layout)",
                default="reference",
                choices=list(MODES),
            ),
            _arg(
                "--selector",
                "a fold's selector folder (e.g. selectors/corrected/fold_0): the "
                "learned selection instead of the paper's least-collision rule",
                "",
                default=None,
            ),
        ),
    ),
    Command(
        "check",
        "this run's headline numbers against the committed ones",
        "pipeline.check:main",
        (
            _arg("--against", "a git revision, or a folder holding reports/", default="HEAD"),
            _arg("--tolerance", "absolute, for non-integer numbers", type=float, default=0.001),
            _arg("--repo", "the checkout whose reports are compared", default="."),
            _arg("--all", "print every number, not only those that differ", action="store_true"),
        ),
    ),
    Command(
        "export",
        "the ingested trials in another tool's format",
        "pipeline.export.run:main",
        (
            _arg("format", "lerobot: a LeRobot v3.0 dataset", choices=["lerobot"]),
            _arg("--in", "ingest output folder", "ingest", dest="inp", default="data/ingested"),
            _arg("--out", "output folder (replaced atomically)", required=True),
            _arg(
                "--splits",
                "a train output folder (e.g. models): its cross-participant folds per episode",
                "train",
                default=None,
            ),
            _arg("--workers", "participants written at once", type=int, default=2),
            QUIET,
        ),
    ),
    Command(
        "check-mcap",
        "MCAP files (or folders of them) read as Foxglove does",
        "pipeline.mcap_check:main",
        (
            _arg("paths", "files or folders", nargs="+"),
            _arg("--every", "validate every n-th message after --full files", type=int, default=50),
            _arg("--full", "files whose every message is validated", type=int, default=3),
            _arg("--workers", "files checked at once", type=int, default=2),
            QUIET,
        ),
    ),
    Command(
        "view",
        "open (or --save) a rerun recording of one segmented demo",
        "pipeline.segment.view:main",
        (
            _arg("participant", "e.g. sub_01"),
            _arg("trial", "e.g. 25 or T025"),
            _arg("--in", "ingest output folder", "ingest", dest="inp", default="data/ingested"),
            _arg(
                "--mode",
                "reference | corrected (structured trials) | general (any block, found rows)",
                default="reference",
                choices=list(MODES),
            ),
            _arg("--save", "write FILE.rrd instead of opening a viewer", default=None),
        ),
    ),
    Command(
        "results",
        "docs/results.md from the committed reports",
        "pipeline.results:main",
        (
            _arg("--root", "the repository holding reports/ and data/", default="."),
            _arg("--out", "where the page goes", default="docs/results.md"),
        ),
    ),
)
BY_NAME = {c.name: c for c in COMMANDS}
