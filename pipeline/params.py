"""Typed, frozen parameters per stage, mirroring the sections of params.yaml.

Each dataclass validates itself on construction and `from_dict` rejects unknown keys, so a
typo in params.yaml fails loudly with the valid choices.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any, TypeVar

import yaml

from pipeline.errors import ParamsError

T = TypeVar("T")
_TRIAL_REF = re.compile(r"^sub_\d{2}/T\d{3}$")


def _from_dict(cls: type[T], section: str, values: dict[str, Any] | None) -> T:
    values = dict(values or {})
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ParamsError(
            f"params '{section}': unknown key(s) {unknown}; valid keys: {sorted(names)}"
        )
    for f in dataclasses.fields(cls):
        if f.name in values and isinstance(values[f.name], list):
            values[f.name] = tuple(values[f.name])
    return cls(**values)


@dataclasses.dataclass(frozen=True)
class IngestParams:
    """Section `ingest` of params.yaml.

    Attributes:
        workers: worker processes (participants are parsed in parallel).
        rerun_trials: trials ('sub_01/T025') drawn in logs/ingest.rrd.
        mcap_compression: 'zstd' or '' (none) for the MCAP chunks.
        mcap_zstd_level: zstd level for the MCAP chunks.
    """

    workers: int = 2
    rerun_trials: tuple[str, ...] = ("sub_01/T025", "sub_01/T012", "sub_02/T011", "sub_03/T004")
    mcap_compression: str = "zstd"
    mcap_zstd_level: int = 1

    def __post_init__(self):
        if not isinstance(self.workers, int) or self.workers < 1:
            raise ParamsError(f"ingest.workers must be an integer >= 1, got {self.workers!r}")
        bad = [t for t in self.rerun_trials if not _TRIAL_REF.match(str(t))]
        if bad:
            raise ParamsError(f"ingest.rerun_trials: {bad} are not of the form 'sub_01/T025'")
        if self.mcap_compression not in ("zstd", ""):
            raise ParamsError(
                f"ingest.mcap_compression must be 'zstd' or '', got {self.mcap_compression!r}"
            )

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None) -> IngestParams:
        return _from_dict(cls, "ingest", values)


@dataclasses.dataclass(frozen=True)
class SegmentParams:
    """Section `segment` of params.yaml.

    Attributes:
        modes: which modes to produce ('reference': the authors' code, quirks included;
            'corrected': plain bugs fixed; see docs/decisions.md).
        workers: worker processes (participants in parallel).
        rerun_demos: demos ('sub_01/T025') drawn in logs/segment.rrd.
        rerun_mode: the mode drawn in logs/segment.rrd.
    """

    modes: tuple[str, ...] = ("reference", "corrected")
    workers: int = 2
    rerun_demos: tuple[str, ...] = ("sub_01/T025", "sub_01/T012", "sub_01/T011", "sub_02/T020")
    rerun_mode: str = "reference"

    def __post_init__(self):
        from pipeline.core.modes import MODES

        bad = [m for m in self.modes if m not in MODES]
        if bad or not self.modes:
            raise ParamsError(f"segment.modes: {bad or 'empty'}; valid: {sorted(MODES)}")
        if not isinstance(self.workers, int) or self.workers < 1:
            raise ParamsError(f"segment.workers must be an integer >= 1, got {self.workers!r}")
        bad = [t for t in self.rerun_demos if not _TRIAL_REF.match(str(t))]
        if bad:
            raise ParamsError(f"segment.rerun_demos: {bad} are not of the form 'sub_01/T025'")
        if self.rerun_mode not in self.modes:
            raise ParamsError(f"segment.rerun_mode {self.rerun_mode!r} is not in {self.modes}")

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None) -> SegmentParams:
        return _from_dict(cls, "segment", values)


@dataclasses.dataclass(frozen=True)
class TrainParams:
    """Section `train` of params.yaml.

    Attributes:
        protocol: 'paper' (random 19/5 participant draws, test sets may overlap) or
            'groupkfold' (disjoint test groups).
        folds: number of splits.
        train_participants: participants in each training set ('paper').
        seed: seeds the splits and every random draw of the training.
        mc_splits: Monte-Carlo validation splits per learner.
        path_max_rows: cap on the weighted training rows of Cc (its RBF SVM on all ~68k
            rows takes ~55 s a fit here); null trains on all of them.
        gp_active_set: rows on which Ra's hyper-parameters are fitted.
        workers: worker processes (mode x fold jobs in parallel).
    """

    protocol: str = "paper"
    folds: int = 5
    train_participants: int = 19
    seed: int = 1
    mc_splits: int = 5
    path_max_rows: int | None = 20000
    gp_active_set: int = 1000
    workers: int = 2

    def __post_init__(self):
        if self.protocol not in ("paper", "groupkfold"):
            raise ParamsError(f"train.protocol {self.protocol!r}; valid: ['groupkfold', 'paper']")
        for name in ("folds", "train_participants", "mc_splits", "gp_active_set", "workers"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ParamsError(f"train.{name} must be an integer >= 1, got {value!r}")
        if self.path_max_rows is not None and self.path_max_rows < 100:
            raise ParamsError("train.path_max_rows must be null or at least 100")

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None) -> TrainParams:
        return _from_dict(cls, "train", values)


CONDITIONS = ("generalisation_1", "generalisation_2_5", "generalisation_2_7", "generalisation_2_9")
METHODS = ("hlp", "sto", "line")


@dataclasses.dataclass(frozen=True)
class DeployParams:
    """Section `deploy` of params.yaml.

    Attributes:
        conditions: robot experiments to run (CONDITIONS).
        scenes: scenes per condition (the first ones of the seeded sequence, so a smaller
            run is a prefix of a larger one).
        seed: seeds the scene generators and the optimiser's noise.
        mode, fold: whose trained models plan HLP's initialisation.
        methods: of 'hlp', 'sto', 'line'.
        samples, iterations, patience, time_limit [s], noise, update ('greedy' |
            'softmax'): the optimiser (sto.StoParams).
        workers: runs at once (Ray; 0: in this process); threads: rollout threads per run;
        ray_address: an existing Ray cluster (null: a local one).
        rerun_scenes: scenes per condition drawn in logs/deploy.rrd, every method.
        power_scenes: Generalisation I scenes of the immovable-obstacle and free-corridor
            checks.
    """

    conditions: tuple[str, ...] = CONDITIONS
    scenes: int = 6
    seed: int = 7
    mode: str = "corrected"
    fold: int = 0
    methods: tuple[str, ...] = METHODS
    samples: int = 16
    iterations: int = 40
    patience: int = 15
    time_limit: float = 180.0
    noise: float = 0.3
    update: str = "greedy"
    workers: int = 2
    threads: int = 1
    ray_address: str | None = None
    rerun_scenes: int = 2
    power_scenes: int = 20

    def __post_init__(self):
        for name in ("conditions", "methods"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        for name, valid in (("conditions", CONDITIONS), ("methods", METHODS)):
            values = getattr(self, name)
            unknown = sorted(set(values) - set(valid))
            if unknown or not values:
                raise ParamsError(f"deploy.{name} {unknown or '[]'}; valid: {list(valid)}")
        if self.mode not in ("reference", "corrected"):
            raise ParamsError(f"deploy.mode {self.mode!r}; valid: ['corrected', 'reference']")
        if self.update not in ("greedy", "softmax"):
            raise ParamsError(f"deploy.update {self.update!r}; valid: ['greedy', 'softmax']")
        for name in ("scenes", "samples", "iterations", "patience", "threads"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ParamsError(f"deploy.{name} must be an integer >= 1, got {value!r}")
        for name in ("fold", "rerun_scenes", "power_scenes", "seed", "workers"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ParamsError(f"deploy.{name} must be an integer >= 0, got {value!r}")
        for name in ("time_limit", "noise"):
            value = getattr(self, name)
            if not isinstance(value, int | float) or isinstance(value, bool):
                raise ParamsError(f"deploy.{name} must be a number, got {value!r}")
        if not (self.time_limit > 0 and 0 < self.noise <= 1):
            raise ParamsError("deploy.time_limit must be > 0 and deploy.noise in (0, 1]")
        if self.ray_address is not None and not isinstance(self.ray_address, str):
            raise ParamsError(
                f"deploy.ray_address must be a string or null, got {self.ray_address!r}"
            )

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None) -> DeployParams:
        return _from_dict(cls, "deploy", values)


def load_section(path: str | Path, section: str) -> dict[str, Any]:
    """Read one section of a params.yaml file ({} when the file or section is absent)."""
    path = Path(path)
    if not path.exists():
        return {}
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ParamsError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ParamsError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    value = data.get(section) or {}
    if not isinstance(value, dict):
        raise ParamsError(f"{path}: section '{section}' must be a mapping")
    return value
