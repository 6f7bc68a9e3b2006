# Parameters of every stage. Each section mirrors a frozen dataclass in pipeline/params.py.
data:
  # The dataset as distributed (zip or unpacked folder). CI overrides this with the sample.
  source: ../shared/data/hlp-vr-dataset-T001-T099.zip

ingest:
  workers: 2
  # Trials drawn in logs/ingest.rrd (participant/TNNN); missing ones are skipped.
  rerun_trials:
    - sub_01/T025
    - sub_01/T012
    - sub_02/T011
    - sub_03/T004
  mcap_compression: zstd
  mcap_zstd_level: 1

segment:
  # reference: the authors' code, quirks included; corrected: plain bugs fixed (docs/decisions.md)
  modes:
    - reference
    - corrected
  workers: 2
  # Demos drawn in logs/segment.rrd, in rerun_mode.
  rerun_demos:
    - sub_01/T025
    - sub_01/T012
    - sub_01/T011
    - sub_02/T020
  rerun_mode: reference

train:
  # paper: 5 random 19/5 participant draws (test sets may overlap); groupkfold: disjoint folds
  protocol: paper
  folds: 5
  train_participants: 19
  seed: 1
  mc_splits: 5
  # Cc's RBF SVM on all ~68k rows takes ~55 s a fit; its training set is capped (null: all)
  segment_max_rows: 20000
  gp_active_set: 1000
  workers: 2
