"""logs/train.rrd: what the learners learned, one view per learner and metric.

- Validation (a tab per mode): the accuracies (total, positive, negative class) of Cg, Co, Cc
  and Cd on a 0-1 axis, the RMSE of Ra's two regressors [rad] on their own axis, over the
  Monte-Carlo splits (timeline `mc_split`), one line per fold.
- Training rows: the rows each split trained on, per learner, on its own axis.
- Features (a tab per mode): each feature's distribution for the two classes, as the share
  of the class's examples per bin (30 equal bins over the feature's range), drawn as two
  curves over the feature's values (2D views: x the feature, y the share, up).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
import rerun as rr
import rerun.blueprint as rrb

from pipeline import rerun_io, store
from pipeline.learning import learners as L

CLASSIFIERS = ("gap", "object", "path", "direction")
REGRESSORS = ("arm_sh", "arm_el")
ACCURACIES = ("total", "positive", "negative")
CLASS_COLOURS = {"0": (90, 140, 230), "1": (230, 120, 60)}


@dataclasses.dataclass(frozen=True)
class LearnerScores:
    """Validation scores of one learner's Monte-Carlo splits in one mode and fold."""

    mode: str
    learner: str
    fold: int
    scores: list[dict]  # per split: metric -> value
    chosen: int


@dataclasses.dataclass(frozen=True)
class FeatureHistogram:
    """A feature's distribution per class: shared bin edges and counts per class."""

    mode: str
    learner: str
    feature: str
    edges: np.ndarray
    counts: dict[str, np.ndarray]


def save_recording(path, models_dir, seg_dir, modes, tables: dict, bins: int = 30) -> None:
    """logs/train.rrd from the saved cards and the example tables (`tables`: learner ->
    example table name)."""
    models_dir, seg_dir = Path(models_dir), Path(seg_dir)
    scores = [
        LearnerScores(c["mode"], c["learner"], c["fold"], c["validation"], c["chosen_split"])
        for c in (store.card(p) for p in sorted(models_dir.glob("*/fold_*/*.json")))
    ]
    histograms = []
    for mode in modes:
        for learner in ("gap", "object", "path"):
            df = pd.read_parquet(seg_dir / mode / f"{tables[learner]}.parquet")
            for feature in L.FEATURES[learner]:
                values = df[feature].to_numpy(dtype=float)
                edges = np.histogram_bin_edges(values, bins)
                counts = {str(c): np.histogram(values[df["label"] == c], edges)[0] for c in (0, 1)}
                histograms.append(FeatureHistogram(mode, learner, feature, edges, counts))
    save_training(path, scores, histograms)


def _blueprint(modes: list[str], histograms: list[FeatureHistogram]) -> rrb.Blueprint:
    unit = rrb.ScalarAxis(range=(0.0, 1.0))
    tabs = []
    for mode in modes:
        views = [
            rrb.TimeSeriesView(
                origin=f"train/{mode}/{learner}/accuracy",
                name=f"{learner}: validation accuracy",
                axis_y=unit,
            )
            for learner in CLASSIFIERS
        ] + [
            rrb.TimeSeriesView(origin=f"train/{mode}/{learner}/rmse", name=f"{learner}: RMSE [rad]")
            for learner in REGRESSORS
        ]
        tabs.append(rrb.Grid(*views, name=f"validation ({mode})"))
    tabs.append(
        rrb.Grid(
            *(
                rrb.TimeSeriesView(origin=f"rows/{learner}", name=f"{learner}: training rows")
                for learner in (*CLASSIFIERS, *REGRESSORS)
            ),
            name="training rows",
        )
    )
    for mode in modes:
        views = [
            rrb.Spatial2DView(
                origin=f"features/{h.mode}/{h.learner}/{h.feature}",
                name=f"{h.learner}: {h.feature} (share per bin)",
            )
            for h in histograms
            if h.mode == mode
        ]
        if views:
            tabs.append(rrb.Grid(*views, name=f"features ({mode})"))
    return rrb.Blueprint(rrb.Tabs(*tabs), rrb.TimePanel(timeline="mc_split"), collapse_panels=True)


def save_training(
    path: str | Path, scores: list[LearnerScores], histograms: list[FeatureHistogram]
) -> None:
    """Write logs/train.rrd."""
    modes = sorted({s.mode for s in scores} | {h.mode for h in histograms})
    save = rerun_io.save_recording
    save(path, _blueprint(modes, histograms), lambda rec: _log(rec, scores, histograms))


def _log(rec: rr.RecordingStream, scores: list[LearnerScores], histograms) -> None:
    for s in scores:
        splits = [rr.TimeColumn("mc_split", sequence=np.arange(len(s.scores)))]
        group = "rmse" if s.learner in REGRESSORS else "accuracy"
        metrics = ["rmse"] if group == "rmse" else [m for m in ACCURACIES if m in s.scores[0]]
        for metric in metrics:
            entity = f"train/{s.mode}/{s.learner}/{group}/{metric}/fold_{s.fold}"
            rec.log(entity, rr.SeriesLines(names=f"{metric}, fold {s.fold}"), static=True)
            values = np.array([split[metric] for split in s.scores], dtype=np.float64)
            rec.send_columns(entity, indexes=splits, columns=rr.Scalars.columns(scalars=values))
        if "train_rows" in s.scores[0]:
            rows = np.array([split["train_rows"] for split in s.scores], dtype=np.float64)
            entity = f"rows/{s.learner}/{s.mode}/fold_{s.fold}"
            rec.log(entity, rr.SeriesLines(names=f"{s.mode}, fold {s.fold}"), static=True)
            rec.send_columns(entity, indexes=splits, columns=rr.Scalars.columns(scalars=rows))
        shown = ", ".join(f"{m} {s.scores[s.chosen][m]:.4f}" for m in metrics)
        rec.log(
            f"train/{s.mode}/{s.learner}/chosen/fold_{s.fold}",
            rr.TextDocument(f"chosen split {s.chosen}: {shown}"),
            static=True,
        )
    for h in histograms:
        centres = (h.edges[:-1] + h.edges[1:]) / 2
        span = max(float(h.edges[-1] - h.edges[0]), 1e-9)
        x = (centres - h.edges[0]) / span  # the feature's range drawn as 0..1 wide
        root = f"features/{h.mode}/{h.learner}/{h.feature}"
        for label, counts in h.counts.items():
            share = counts / max(1, counts.sum())
            rec.log(
                f"{root}/class_{label}",
                rr.LineStrips2D(
                    [np.column_stack([x, -share])],  # rerun's 2D y points down
                    colors=[CLASS_COLOURS[label]],
                    labels=[f"class {label}"],
                    radii=[0.004],
                ),
                static=True,
            )
        rec.log(
            f"{root}/range",
            rr.TextDocument(f"{h.feature}: {h.edges[0]:.3g} .. {h.edges[-1]:.3g} (x)"),
            static=True,
        )
