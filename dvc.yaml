stages:
  ingest:
    cmd: hlp ingest --source ${data.source} --out data/ingested --rrd logs/ingest.rrd --quiet
    deps:
      - ${data.source}
      - pipeline/ingest
      - pipeline/dataset.py
      - pipeline/schemas.py
      - pipeline/mcap_io.py
      - pipeline/rerun_io.py
      - pipeline/params.py
      - pipeline/atomic.py
    params:
      - data.source
      - ingest
    outs:
      - data/ingested/trials.parquet
      - data/ingested/frames
      - data/ingested/objects.parquet
      - data/ingested/interactions.parquet
      - data/ingested/mcap
      - logs/ingest.rrd
    metrics:
      - data/ingested/report.json:
          cache: false
  segment:
    cmd: hlp segment --in data/ingested --out data/segmented --rrd logs/segment.rrd --quiet
    deps:
      - data/ingested/trials.parquet
      - data/ingested/frames
      - data/ingested/objects.parquet
      - data/ingested/interactions.parquet
      - pipeline/core
      - pipeline/segment
      - pipeline/schemas.py
      - pipeline/rerun_io.py
      - pipeline/params.py
    params:
      - segment
    outs:
      - data/segmented/reference
      - data/segmented/corrected
      - logs/segment.rrd
    metrics:
      - data/segmented/report.json:
          cache: false
  train:
    cmd: hlp train --in data/segmented --out models --rrd logs/train.rrd --quiet
    deps:
      - data/segmented/reference
      - data/segmented/corrected
      - pipeline/train
      - pipeline/core/modes.py
      - pipeline/rerun_io.py
    params:
      - train
      - segment.modes
    outs:
      - models
      - logs/train.rrd
  evaluate:
    cmd: hlp evaluate --ingest data/ingested --segmented data/segmented --models models --out data/evaluated --reports reports --rrd logs/evaluate.rrd --quiet
    deps:
      - data/ingested/trials.parquet
      - data/segmented/reference
      - data/segmented/corrected
      - models
      - pipeline/core
      - pipeline/evaluate
      - pipeline/train/adapter.py
      - pipeline/rerun_io.py
    params:
      - segment.modes
    outs:
      - data/evaluated
      - logs/evaluate.rrd
      - reports/s_hlp_by_participant.png:
          cache: false
      - reports/confusion_reference.png:
          cache: false
      - reports/confusion_corrected.png:
          cache: false
      - reports/table1.md:
          cache: false
    metrics:
      - reports/table1.json:
          cache: false
    plots:
      - reports/confusion_reference.csv:
          cache: false
          template: confusion
          x: actual
          y: predicted
      - reports/confusion_corrected.csv:
          cache: false
          template: confusion
          x: actual
          y: predicted
      - reports/s_hlp_by_participant.csv:
          cache: false
          template: bar_horizontal
          x: reference
          y: participant
  deploy:
    # Progress on stderr (no --quiet): a line every 10 s under dvc repro.
    cmd: hlp deploy --models models --out data/deployed --reports reports --rrd logs/deploy.rrd --cache data/deploy_cache
    deps:
      - models
      - pipeline/core
      - pipeline/deploy
      # train/adapter.py imports train/run.py, which imports ingest/run.py
      - pipeline/train
      - pipeline/ingest
      - pipeline/mcap_io.py
      - pipeline/dataset.py
      - pipeline/parallel.py
      - pipeline/rerun_io.py
      - pipeline/schemas.py
      - pipeline/params.py
      - pipeline/atomic.py
      - pipeline/errors.py
    params:
      - deploy
    outs:
      - data/deployed
      - logs/deploy.rrd
      # Finished runs, keyed by everything a result depends on: kept between runs.
      - data/deploy_cache:
          persist: true
          cache: false
      - reports/robot.md:
          cache: false
      - reports/robot_success.png:
          cache: false
    metrics:
      - reports/robot.json:
          cache: false
