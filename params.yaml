# Parameters of every stage. Each section mirrors a frozen dataclass in pipeline/params.py.
data:
  # The dataset as distributed: a zip or an unpacked folder, or a list of them (a dataset in
  # parts, read as one). CI overrides this with the sample archive.
  source:
    - ../shared/data/hlp-vr-dataset-T001-T099.zip
    - ../shared/data/hlp-vr-unstructured-part.zip
  # The folder that holds the sources: the ingest stage's DVC dependency.
  root: ../shared/data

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
  # reference: the authors' code, quirks included; corrected: plain bugs fixed; general: the
  # corrected mode in the generalised model (any layout, every block) (docs/decisions.md)
  modes:
    - reference
    - corrected
    - general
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
  # Cc trains on all its rows, but in the modes listed here, whose weighted training rows are
  # capped: the general mode's ~83k-row fits take ~40 s each (docs/decisions.md, "Train")
  path_max_rows:
    general: 20000
  # Ra's training rows per split, capped in the modes listed here: the general mode's
  # ~6,800-row GP fits take ~6 s each, ~2 s at 4,000 (docs/decisions.md, "The main job's time")
  arm_max_rows:
    general: 4000
  # The blocks whose demos the general mode's learners learn from (Table I's modes, reference
  # and corrected, learn from the structured block only, the paper's protocol).
  general_blocks:
    - practice
    - structured
    - unstructured
  gp_active_set: 1000
  # Fits at once; every Monte-Carlo split of every learner, mode and fold is one task, on a
  # local process pool or on Ray (a local one, or the cluster at ray_address).
  workers: 2
  backend: process
  ray_address: null

select:
  # The learned path selector (docs/decisions.md, "Select"): per fold of these modes, trained
  # on candidate paths that learners trained without each inner group planned for that group.
  modes:
    - corrected
    - general
  inner_groups: 3
  inner_mc_splits: 1
  # The ridge penalties chosen among, per fold on the inner groups, with the paths chosen
  # among, the feature set and the model family (ridge or boosted trees) (docs/decisions.md).
  alphas:
    - 1.0
    - 100.0
  seed: 1
  workers: 2

heldout:
  # Scenes nobody in training did: folds over the 30 shared scenes and the participants
  # together (docs/decisions.md, "Scenes nobody in training did").
  mode: corrected
  folds: 5
  seed: 1
  workers: 2

curve:
  # The learning curve: s_HLP on unseen participants against the number of training
  # participants, both selections (docs/decisions.md, "Select").
  mode: corrected
  sizes: [3, 6, 9, 12, 15, 19]
  draws: 2
  seed: 1
  workers: 2

evaluate:
  workers: 2
  # Test trials drawn in logs/evaluate.rrd.
  rerun_trials: 4
  # Calibration to a new person (reports/calibration_*): k of their own demos, each
  # person's demos shuffled this many times.
  calibration_ks: [0, 1, 2, 5, 10, 20, 40]
  calibration_draws: 5
  calibration_seed: 1

deploy:
  # generalisation_1 (Table II) and generalisation_2_{5,7,9} (Table III)
  conditions:
    - generalisation_1
    - generalisation_2_5
    - generalisation_2_7
    - generalisation_2_9
  # Scenes per condition: the first ones of the seeded sequence. `dvc repro` runs a labelled
  # smoke run; the full sweep (reports/full/design.md) runs 30 with 3 seeds.
  scenes: 3
  # Optimiser seeds per scene and optimised method (the straight line runs once).
  seeds: 1
  seed: 7
  # Whose models plan HLP's initialisation.
  mode: corrected
  fold: 0
  # hlp, sto and corridor run the same optimiser; line is the straight line without it.
  methods:
    - hlp
    - sto
    - corridor
    - line
  # The optimiser, the lineage's settings (docs/robot.md): rollouts an iteration, the budget
  # in iterations, patience, noise (of each control's half range), update rule, a far cap
  # in simulation steps and one on the wall clock [s].
  optimiser:
    samples: 30
    iterations: 40
    patience: 15
    budget_steps: 8000000
    noise: 0.3
    update: greedy
    wall_cap: 1800.0
  # Every method's initial sequence moves each joint at most at this share of its limit.
  speed_fraction: 0.5
  # Runs at once on Ray (0: in this process), rollout threads per run, a cluster's address.
  workers: 2
  threads: 1
  ray_address: null
  rerun_scenes: 2
  # Generalisation I scenes of the immovable-obstacle and free-corridor checks.
  power_scenes: 20
