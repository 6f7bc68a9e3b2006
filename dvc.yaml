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
