# The pipeline. Each stage lists every project file its command imports (tests/test_dvc_deps.py
# checks it), so an edit to any of them re-runs the stage. Progress bars go to stderr. The
# metrics files hold the headline numbers (`dvc metrics show`); the full reports beside them.
stages:
  ingest:
    cmd: hlp ingest --out data/ingested --rrd logs/ingest.rrd
    deps:
    - ${data.root}
    - pipeline/__init__.py
    - pipeline/atomic.py
    - pipeline/cli.py
    - pipeline/core/__init__.py
    - pipeline/core/modes.py
    - pipeline/dataset.py
    - pipeline/display.py
    - pipeline/errors.py
    - pipeline/ingest
    - pipeline/ingested.py
    - pipeline/mcap_io.py
    - pipeline/parallel.py
    - pipeline/paramfile.py
    - pipeline/params.py
    - pipeline/provenance.py
    - pipeline/rerun_io.py
    - pipeline/schemas.py
    - pipeline/stages.py
    - pipeline/tables.py
    params:
    - data.source
    - data.root
    - ingest
    outs:
    - data/ingested/trials.parquet
    - data/ingested/frames
    - data/ingested/objects.parquet
    - data/ingested/interactions.parquet
    - data/ingested/mcap
    - data/ingested/report.json:
        cache: false
    metrics:
    - data/ingested/metrics.json:
        cache: false
  segment:
    cmd: hlp segment --in data/ingested --out data/segmented --rrd logs/segment.rrd
    deps:
    - data/ingested/trials.parquet
    - data/ingested/frames
    - data/ingested/objects.parquet
    - data/ingested/interactions.parquet
    - pipeline/__init__.py
    - pipeline/atomic.py
    - pipeline/cli.py
    - pipeline/core/__init__.py
    - pipeline/core/arm.py
    - pipeline/core/exact.py
    - pipeline/core/examples.py
    - pipeline/core/geometry.py
    - pipeline/core/layout.py
    - pipeline/core/layout_segmentation.py
    - pipeline/core/modes.py
    - pipeline/core/segmentation.py
    - pipeline/core/taskspace.py
    - pipeline/dataset.py
    - pipeline/demos.py
    - pipeline/display.py
    - pipeline/errors.py
    - pipeline/ingested.py
    - pipeline/parallel.py
    - pipeline/paramfile.py
    - pipeline/params.py
    - pipeline/provenance.py
    - pipeline/rerun_io.py
    - pipeline/schemas.py
    - pipeline/segment
    - pipeline/stages.py
    - pipeline/tables.py
    params:
    - segment
    outs:
    - data/segmented/reference
    - data/segmented/corrected
    - data/segmented/general
    - data/segmented/report.json:
        cache: false
    metrics:
    - data/segmented/metrics.json:
        cache: false
  train:
    cmd: hlp train --in data/segmented --out models --rrd logs/train.rrd
    deps:
    - data/segmented/reference
    - data/segmented/corrected
    - data/segmented/general
    - pipeline/__init__.py
    - pipeline/atomic.py
    - pipeline/cli.py
    - pipeline/core/__init__.py
    - pipeline/core/exact.py
    - pipeline/core/geometry.py
    - pipeline/core/modes.py
    - pipeline/core/taskspace.py
    - pipeline/dataset.py
    - pipeline/display.py
    - pipeline/errors.py
    - pipeline/learning/__init__.py
    - pipeline/learning/fold.py
    - pipeline/learning/gp.py
    - pipeline/learning/learners.py
    - pipeline/learning/sampling.py
    - pipeline/parallel.py
    - pipeline/paramfile.py
    - pipeline/params.py
    - pipeline/provenance.py
    - pipeline/rerun_io.py
    - pipeline/schemas.py
    - pipeline/splits.py
    - pipeline/stages.py
    - pipeline/store.py
    - pipeline/tables.py
    - pipeline/train
    params:
    - train
    - segment.modes
    outs:
    - models
  select:
    cmd: hlp select --ingest data/ingested --segmented data/segmented --models models --out selectors
    deps:
    - data/ingested/trials.parquet
    - data/ingested/frames
    - data/ingested/objects.parquet
    - data/ingested/interactions.parquet
    - data/segmented/reference
    - data/segmented/corrected
    - models
    - pipeline/__init__.py
    - pipeline/atomic.py
    - pipeline/cli.py
    - pipeline/core/__init__.py
    - pipeline/core/arm.py
    - pipeline/core/exact.py
    - pipeline/core/examples.py
    - pipeline/core/geometry.py
    - pipeline/core/layout.py
    - pipeline/core/layout_segmentation.py
    - pipeline/core/metric.py
    - pipeline/core/modes.py
    - pipeline/core/planner.py
    - pipeline/core/rows.py
    - pipeline/core/segmentation.py
    - pipeline/core/selection.py
    - pipeline/core/taskspace.py
    - pipeline/dataset.py
    - pipeline/demos.py
    - pipeline/errors.py
    - pipeline/ingested.py
    - pipeline/learning
    - pipeline/models.py
    - pipeline/parallel.py
    - pipeline/paramfile.py
    - pipeline/params.py
    - pipeline/plan/__init__.py
    - pipeline/plan/candidates.py
    - pipeline/plan/demos.py
    - pipeline/plan/harness.py
    - pipeline/provenance.py
    - pipeline/schemas.py
    - pipeline/segmented.py
    - pipeline/select
    - pipeline/splits.py
    - pipeline/stages.py
    - pipeline/store.py
    - pipeline/tables.py
    params:
    - select
    - train
    outs:
    - selectors
  heldout:
    cmd: hlp heldout --ingest data/ingested --segmented data/segmented --out data/heldout --reports reports
    deps:
    - data/ingested/trials.parquet
    - data/ingested/frames
    - data/ingested/objects.parquet
    - data/ingested/interactions.parquet
    - data/segmented/corrected
    - pipeline/__init__.py
    - pipeline/atomic.py
    - pipeline/cli.py
    - pipeline/core/__init__.py
    - pipeline/core/arm.py
    - pipeline/core/exact.py
    - pipeline/core/examples.py
    - pipeline/core/geometry.py
    - pipeline/core/layout.py
    - pipeline/core/layout_segmentation.py
    - pipeline/core/metric.py
    - pipeline/core/modes.py
    - pipeline/core/planner.py
    - pipeline/core/rows.py
    - pipeline/core/segmentation.py
    - pipeline/core/selection.py
    - pipeline/core/taskspace.py
    - pipeline/dataset.py
    - pipeline/demos.py
    - pipeline/errors.py
    - pipeline/heldout
    - pipeline/ingested.py
    - pipeline/learning
    - pipeline/models.py
    - pipeline/parallel.py
    - pipeline/paramfile.py
    - pipeline/params.py
    - pipeline/plan/__init__.py
    - pipeline/plan/candidates.py
    - pipeline/plan/demos.py
    - pipeline/plan/harness.py
    - pipeline/plan/heldout.py
    - pipeline/provenance.py
    - pipeline/schemas.py
    - pipeline/segmented.py
    - pipeline/stages.py
    - pipeline/store.py
    - pipeline/tables.py
    params:
    - heldout
    - select
    - train
    outs:
    - data/heldout
    - reports/scene_heldout.md:
        cache: false
    - reports/scene_heldout.png:
        cache: false
    - reports/scene_heldout.json:
        cache: false
    metrics:
    - reports/scene_heldout_metrics.json:
        cache: false
    plots:
    - reports/scene_heldout.csv:
        cache: false
        template: bar_horizontal
        x: s_hlp
        y: what
        x_label: s_HLP on scenes nobody in training did (trial mean)
        y_label: method or ceiling
        title: The planner on held-out scenes against the people's own agreement
  curve:
    cmd: hlp curve --ingest data/ingested --segmented data/segmented --models models --selectors selectors --out data/curve --reports reports
    deps:
    - selectors
    - data/ingested/trials.parquet
    - data/ingested/frames
    - data/ingested/objects.parquet
    - data/ingested/interactions.parquet
    - data/segmented/reference
    - data/segmented/corrected
    - models
    - pipeline/__init__.py
    - pipeline/atomic.py
    - pipeline/cli.py
    - pipeline/core/__init__.py
    - pipeline/core/arm.py
    - pipeline/core/exact.py
    - pipeline/core/examples.py
    - pipeline/core/geometry.py
    - pipeline/core/layout.py
    - pipeline/core/layout_segmentation.py
    - pipeline/core/metric.py
    - pipeline/core/modes.py
    - pipeline/core/planner.py
    - pipeline/core/rows.py
    - pipeline/core/segmentation.py
    - pipeline/core/selection.py
    - pipeline/core/taskspace.py
    - pipeline/curve
    - pipeline/dataset.py
    - pipeline/demos.py
    - pipeline/errors.py
    - pipeline/ingested.py
    - pipeline/learning
    - pipeline/models.py
    - pipeline/parallel.py
    - pipeline/paramfile.py
    - pipeline/params.py
    - pipeline/plan/__init__.py
    - pipeline/plan/candidates.py
    - pipeline/plan/demos.py
    - pipeline/plan/harness.py
    - pipeline/provenance.py
    - pipeline/schemas.py
    - pipeline/segmented.py
    - pipeline/splits.py
    - pipeline/stages.py
    - pipeline/store.py
    - pipeline/tables.py
    params:
    - curve
    - select
    - train
    outs:
    - data/curve
    - reports/learning_curve.csv:
        cache: false
    - reports/learning_curve.json:
        cache: false
    - reports/learning_curve.png:
        cache: false
  evaluate:
    cmd: hlp evaluate --ingest data/ingested --segmented data/segmented --models models --selectors selectors --out data/evaluated --reports reports --rrd logs/evaluate.rrd --heldout reports/scene_heldout.json
    deps:
    - reports/scene_heldout.json
    - selectors
    - data/ingested/trials.parquet
    - data/segmented/reference
    - data/segmented/corrected
    - data/segmented/general
    - models
    - pipeline/__init__.py
    - pipeline/atomic.py
    - pipeline/cli.py
    - pipeline/core
    - pipeline/dataset.py
    - pipeline/demos.py
    - pipeline/display.py
    - pipeline/errors.py
    - pipeline/evaluate
    - pipeline/ingested.py
    - pipeline/inputs.py
    - pipeline/learning/__init__.py
    - pipeline/learning/gp.py
    - pipeline/learning/learners.py
    - pipeline/learning/sampling.py
    - pipeline/learning/selector.py
    - pipeline/models.py
    - pipeline/parallel.py
    - pipeline/paramfile.py
    - pipeline/params.py
    - pipeline/plan/__init__.py
    - pipeline/plan/demos.py
    - pipeline/plan/harness.py
    - pipeline/plan/heldout.py
    - pipeline/provenance.py
    - pipeline/rerun_io.py
    - pipeline/schemas.py
    - pipeline/segmented.py
    - pipeline/splits.py
    - pipeline/stages.py
    - pipeline/store.py
    - pipeline/tables.py
    - pipeline/timings.py
    params:
    - segment.modes
    - evaluate
    outs:
    - data/evaluated
    - reports/s_hlp_by_participant.png:
        cache: false
    - reports/s_hlp_vs_object_rate.png:
        cache: false
    - reports/confusion_reference.png:
        cache: false
    - reports/confusion_corrected.png:
        cache: false
    - reports/table1.md:
        cache: false
    - reports/table1.json:
        cache: false
    - reports/generalisation.md:
        cache: false
    - reports/generalisation.json:
        cache: false
    - reports/generalisation.png:
        cache: false
    - reports/calibration_corrected.md:
        cache: false
    - reports/calibration_corrected.json:
        cache: false
    - reports/calibration_corrected.png:
        cache: false
    - reports/baselines.md:
        cache: false
    - reports/baselines.json:
        cache: false
    - reports/baselines.png:
        cache: false
    metrics:
    - reports/table1_metrics.json:
        cache: false
    - reports/generalisation_metrics.json:
        cache: false
    plots:
    - reports/confusion_reference.csv:
        cache: false
        template: confusion_counts
        x: plan
        y: person
        x_label: the plan's decision (a row)
        y_label: the person's decision
        title: Row decisions, reference mode (rows of held-out trials)
    - reports/confusion_corrected.csv:
        cache: false
        template: confusion_counts
        x: plan
        y: person
        x_label: the plan's decision (a row)
        y_label: the person's decision
        title: Row decisions, corrected mode (rows of held-out trials)
    - reports/s_hlp_by_participant.csv:
        cache: false
        template: bars_by_mode
        x: s_hlp
        y: participant
        x_label: mean s_HLP over the participant's test trials
        y_label: held-out participant
        title: s_HLP per held-out participant, both modes
    - reports/s_hlp_vs_object_rate.csv:
        cache: false
        template: scatter_by_mode
        x: object_rate
        y: s_hlp
        x_label: share of rows in which the participant moved an obstacle
        y_label: mean s_HLP over their test trials
        title: s_HLP against the participant's style (a dot a participant and mode)
    - reports/calibration_corrected.csv:
        cache: false
        template: linear
        x: k
        y: s_hlp
    - reports/baselines.csv:
        cache: false
        template: interval
        x: s_hlp
        y: method
        title: s_HLP on unseen participants per method and block (whiskers 95% over folds; dashed, two people agree)
  deploy:
    cmd: hlp deploy --models models --out data/deployed --reports reports --rrd logs/deploy.rrd --cache data/deploy_cache
    deps:
    - models
    - pipeline/__init__.py
    - pipeline/atomic.py
    - pipeline/cli.py
    - pipeline/core/__init__.py
    - pipeline/core/arm.py
    - pipeline/core/exact.py
    - pipeline/core/geometry.py
    - pipeline/core/layout.py
    - pipeline/core/modes.py
    - pipeline/core/planner.py
    - pipeline/core/rows.py
    - pipeline/core/selection.py
    - pipeline/core/taskspace.py
    - pipeline/dataset.py
    - pipeline/deploy
    - pipeline/display.py
    - pipeline/errors.py
    - pipeline/learning/__init__.py
    - pipeline/learning/gp.py
    - pipeline/learning/learners.py
    - pipeline/learning/sampling.py
    - pipeline/models.py
    - pipeline/parallel.py
    - pipeline/paramfile.py
    - pipeline/params.py
    - pipeline/provenance.py
    - pipeline/rerun_io.py
    - pipeline/schemas.py
    - pipeline/stages.py
    - pipeline/store.py
    - pipeline/timings.py
    params:
    - deploy
    outs:
    - reports/robot.md:
        cache: false
    - reports/robot_success.png:
        cache: false
    - reports/robot.json:
        cache: false
    - reports/robot_anytime.png:
        cache: false
    metrics:
    - reports/robot_metrics.json:
        cache: false
    plots:
    - reports/robot_anytime.csv:
        cache: false
        template: anytime
        x: iterations
        y: share
        x_label: optimiser iterations
        y_label: share of runs, clean success
        title: Robot runs whose kept sequence is a clean success after each iteration (a smoke run, n in robot.md; the full sweep is reports/full/)
  export:
    cmd: hlp export lerobot --in data/ingested --out data/lerobot --splits models
    deps:
    - data/ingested/trials.parquet
    - data/ingested/frames
    - data/ingested/interactions.parquet
    - models/splits.parquet
    - pipeline/__init__.py
    - pipeline/atomic.py
    - pipeline/cli.py
    - pipeline/core/__init__.py
    - pipeline/core/modes.py
    - pipeline/dataset.py
    - pipeline/display.py
    - pipeline/errors.py
    - pipeline/export
    - pipeline/ingested.py
    - pipeline/parallel.py
    - pipeline/schemas.py
    - pipeline/splits.py
    - pipeline/stages.py
    - pipeline/tables.py
    outs:
    - data/lerobot
  results:
    cmd: hlp results --root . --out docs/results.md
    deps:
    - data/ingested/report.json
    - data/segmented/report.json
    - reports/table1.json
    - reports/baselines.json
    - reports/generalisation.json
    - reports/scene_heldout.json
    - reports/learning_curve.json
    - reports/calibration_corrected.json
    - reports/full/robot.json
    - pipeline/__init__.py
    - pipeline/atomic.py
    - pipeline/cli.py
    - pipeline/core/__init__.py
    - pipeline/core/modes.py
    - pipeline/errors.py
    - pipeline/plan/__init__.py
    - pipeline/plan/heldout.py
    - pipeline/results.py
    - pipeline/stages.py
    outs:
    - docs/results.md:
        cache: false
plots:
- learning_curve:
    template: scatter
    x: size
    y:
      reports/learning_curve.csv:
      - least_collision
      - learned
    x_label: training participants
    y_label: s_HLP on unseen participants
