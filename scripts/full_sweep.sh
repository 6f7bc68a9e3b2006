#!/usr/bin/env bash
# The full robot sweep of reports/full/design.md, condition by condition (each one a resumable
# `hlp deploy` on the shared results cache), then the report over all of them from the cache.
# A killed sweep is resumed by running this again. Run it from a checkout of the commit it is
# to report on, with `dvc repro`'s models (MODELS, default models/):
#
#     bash scripts/full_sweep.sh            # about 3 h on 2 cores
#
# Writes reports/full/ (robot.md, robot.json, runs.parquet, the figures) and logs/full_sweep.log.
set -euo pipefail
cd "$(dirname "$0")/.."
MODELS=${MODELS:-models}
CACHE=${CACHE:-data/deploy_cache}
SCENES=$(python3 -c "import json; print(json.load(open('reports/full/design.json'))['scenes'])")
SEEDS=$(python3 -c "import json; print(json.load(open('reports/full/design.json'))['seeds'])")
mkdir -p logs reports/full
for condition in generalisation_1 generalisation_2_5 generalisation_2_7 generalisation_2_9; do
  hlp deploy --models "$MODELS" --cache "$CACHE" --scenes "$SCENES" --seeds "$SEEDS" \
    --conditions "$condition" --out "data/full/$condition" --reports "data/full/$condition/reports"
done
hlp deploy --models "$MODELS" --cache "$CACHE" --scenes "$SCENES" --seeds "$SEEDS" \
  --out data/full/deployed --reports reports/full --records reports/full/runs.parquet \
  --rrd logs/full_deploy.rrd
