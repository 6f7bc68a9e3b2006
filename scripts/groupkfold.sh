#!/usr/bin/env bash
# Table I, the selections and the generalisation report under the second protocol: 5 disjoint
# participant folds (`train.protocol: groupkfold`) instead of the paper's 5 random 19/5 draws.
# Reads the pipeline's ingest and segment outputs (run `dvc repro segment` first); writes
# data/groupkfold/ (models, selectors, per-trial results) and reports/groupkfold/.
#
#     bash scripts/groupkfold.sh          # about 30 minutes on 2 cores
set -euo pipefail
cd "$(dirname "$0")/.."
out=data/groupkfold
mkdir -p "$out" reports/groupkfold
python3 - "$out/params.yaml" <<'PY'
import sys

import yaml

params = yaml.safe_load(open("params.yaml"))
params["train"]["protocol"] = "groupkfold"
yaml.safe_dump(params, open(sys.argv[1], "w"), sort_keys=False)
PY
hlp train --in data/segmented --out "$out/models" --params "$out/params.yaml"
hlp select --ingest data/ingested --segmented data/segmented --models "$out/models" \
  --out "$out/selectors" --params "$out/params.yaml"
hlp evaluate --ingest data/ingested --segmented data/segmented --models "$out/models" \
  --selectors "$out/selectors" --out "$out/evaluated" --reports reports/groupkfold \
  --params "$out/params.yaml"
