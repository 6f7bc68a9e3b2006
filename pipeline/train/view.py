"""logs/train.rrd: what the learners learned, one view per learner and metric.

- Validation (a tab per mode): the accuracies (total, positive, negative class) of Cg, Co, Cc
  and Cd, the RMSE of Ra's two regressors [rad], over the Monte-Carlo splits (timeline
  `mc_split`): each metric's mean over the folds as a line; for the total accuracy and the
  RMSE also the lowest and highest fold, two thin lines of the same colour (the folds'
  band); the axis spans the values drawn.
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


def _blueprint(
    modes: list[str], histograms: list[FeatureHistogram], scores: list[LearnerScores]
) -> rrb.Blueprint:
    legend = rrb.PlotLegend(corner="RightBottom", visible=True)
    tabs = []
    for mode in modes:
        views = [
            rrb.TimeSeriesView(
                origin=f"train/{mode}/{learner}/{group}",
                name=f"{learner}: {'validation accuracy' if group == 'accuracy' else 'RMSE [rad]'}",
                axis_y=rrb.ScalarAxis(range=_span(scores, mode, learner)),
                plot_legend=legend,
            )
            for learner, group in [(c, "accuracy") for c in CLASSIFIERS]
            + [(r, "rmse") for r in REGRESSORS]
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
    return rerun_io.blueprint(tabs, "mc_split")


def save_training(
    path: str | Path, scores: list[LearnerScores], histograms: list[FeatureHistogram]
) -> None:
    """Write logs/train.rrd."""
    modes = sorted({s.mode for s in scores} | {h.mode for h in histograms})
    save = rerun_io.save_recording
    save(path, _blueprint(modes, histograms, scores), lambda rec: _log(rec, scores, histograms))


def _metrics(s: LearnerScores) -> list[str]:
    return ["rmse"] if s.learner in REGRESSORS else [m for m in ACCURACIES if m in s.scores[0]]


def _span(scores: list[LearnerScores], mode: str, learner: str) -> tuple[float, float]:
    """The y range of a learner's panel: its values with a margin (accuracies up to 1, RMSE
    from 0), so that lines bunched in a corner of a fixed 0-1 axis spread out."""
    values = [
        split[m]
        for s in scores
        if s.mode == mode and s.learner == learner
        for split in s.scores
        for m in _metrics(s)
    ]
    if not values:
        return (0.0, 1.0)
    lo, hi = min(values), max(values)
    if learner in REGRESSORS:
        return (0.0, 1.15 * hi if hi > 0 else 1.0)
    pad = max(0.02, 0.1 * (hi - lo))
    return (max(0.0, lo - pad), min(1.0, hi + pad) if hi + pad < 1.0 else 1.0)


METRIC_COLOURS = {"total": (240, 240, 240), "positive": (230, 120, 60),
                  "negative": (90, 140, 230), "rmse": (240, 240, 240)}  # fmt: skip


def _log(rec: rr.RecordingStream, scores: list[LearnerScores], histograms) -> None:
    groups: dict[tuple[str, str], list[LearnerScores]] = {}
    for s in scores:
        groups.setdefault((s.mode, s.learner), []).append(s)
    for (mode, learner), folds in groups.items():
        group = "rmse" if learner in REGRESSORS else "accuracy"
        splits = min(len(s.scores) for s in folds)
        index = [rr.TimeColumn("mc_split", sequence=np.arange(splits))]
        for metric in _metrics(folds[0]):
            values = np.array([[split[metric] for split in s.scores[:splits]] for s in folds])
            colour = METRIC_COLOURS[metric]
            series = {"mean": (values.mean(axis=0), f"{metric}, mean of {len(folds)} folds", 2.5)}
            if metric in ("total", "rmse"):  # the folds' band of the headline metric
                series["lowest"] = (values.min(axis=0), f"{metric}, lowest fold", 0.75)
                series["highest"] = (values.max(axis=0), f"{metric}, highest fold", 0.75)
            for name, (line, label, width) in series.items():
                entity = f"train/{mode}/{learner}/{group}/{metric}/{name}"
                lines = rr.SeriesLines(names=label, colors=[colour], widths=[width])
                rec.log(entity, lines, static=True)
                rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=line))
    for s in scores:
        splits = [rr.TimeColumn("mc_split", sequence=np.arange(len(s.scores)))]
        metrics = _metrics(s)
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
