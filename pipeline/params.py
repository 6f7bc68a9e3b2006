"""Typed, frozen parameters per stage, mirroring the sections of params.yaml (pydantic).

Every key is checked for its type and range when a section is read; an unknown key, a
wrong type (a string for a number, a float for an integer, a bool for either) or a value
out of range is a ParamsError naming the file, the section, the key, what was expected and
what was found. A params file that does not exist is an error, never silent defaults.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
    field_validator,
    model_validator,
)

from pipeline.errors import ParamsError
from pipeline.paramfile import defaults_at, merged

_TRIAL_REF = re.compile(r"^sub_\d{2}/T\d{3}$")
MODES = ("reference", "corrected", "general")
CONDITIONS = ("generalisation_1", "generalisation_2_5", "generalisation_2_7", "generalisation_2_9")
METHODS = ("hlp", "sto", "corridor", "line")
OPTIMISED = ("hlp", "sto", "corridor")  # the methods that run the optimiser

Count = Annotated[StrictInt, Field(ge=1)]
NonNegative = Annotated[StrictInt, Field(ge=0)]
Workers = Annotated[StrictInt, Field(ge=1, le=256)]
_RAY_ADDRESS = re.compile(r"(ray://)?[A-Za-z0-9]([A-Za-z0-9.-]*[A-Za-z0-9])?:[0-9]{1,5}")


def _ray_address(value: str) -> str:
    host_port = value.removeprefix("ray://")
    if value != "auto" and not (
        _RAY_ADDRESS.fullmatch(value) and 1 <= int(host_port.rsplit(":", 1)[1]) <= 65535
    ):
        raise ValueError("expected 'auto', host:port or ray://host:port (a port 1-65535)")
    return value


# An existing Ray cluster: 'auto' (the one this machine's `ray start` made), host:port (its
# GCS, `ray start --head --port`) or ray://host:port (Ray Client); null: a local Ray.
RayAddress = Annotated[StrictStr, AfterValidator(_ray_address)]
TrialRef = Annotated[StrictStr, Field(pattern=_TRIAL_REF.pattern)]
Mode = Literal["reference", "corrected", "general"]
PaperMode = Literal["reference", "corrected"]
Block = Literal["practice", "structured", "unstructured"]


class _Defaulted(BaseModel):
    """A frozen model, unknown keys refused, whose missing keys take their values from the
    repository's params.yaml at `defaults_at` (params.py holds only types and ranges)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    defaults_at: ClassVar[tuple[str, ...]] = ()

    @model_validator(mode="before")
    @classmethod
    def _fill(cls, values: Any) -> Any:
        if not isinstance(values, dict) or not cls.defaults_at:
            return values
        return merged(defaults_at(cls.defaults_at), values)


class _Section(_Defaulted):
    """A params.yaml section."""

    section: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.section:
            cls.defaults_at = (cls.section,)

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None, source: str = "params"):
        """The section from a mapping (a params.yaml section), or ParamsError."""
        try:
            return cls.model_validate(dict(values or {}))
        except ValidationError as exc:
            raise ParamsError(_message(cls, exc, source)) from None


def _model_at(cls: type[BaseModel], loc: tuple) -> type[BaseModel]:
    """The (nested) model that a validation error's location `loc` points into."""
    for name in loc:
        field = cls.model_fields.get(str(name))
        if field is None or not (
            isinstance(field.annotation, type) and issubclass(field.annotation, BaseModel)
        ):
            return cls
        cls = field.annotation
    return cls


def _message(cls: type[_Section], exc: ValidationError, source: str) -> str:
    section = cls.section
    problems = []
    for err in exc.errors():
        key = ".".join(str(p) for p in err["loc"])
        if err["type"] == "extra_forbidden":
            valid = sorted(_model_at(cls, err["loc"][:-1]).model_fields)
            problems.append(f"unknown key '{key}'; valid keys: {valid}")
        elif not key:  # a rule over several keys
            problems.append(err["msg"].removeprefix("Value error, "))
        else:
            problems.append(f"{key}: {err['msg'].lower()}, got {err.get('input')!r}")
    return f"{source}: section '{section}': " + "; ".join(problems)


class IngestParams(_Section):
    """Section `ingest` of params.yaml.

    Attributes:
        workers: worker processes (participants are parsed in parallel).
        rerun_trials: trials ('sub_01/T025') drawn in logs/ingest.rrd.
        mcap_compression: 'zstd' or '' (none) for the MCAP chunks.
        mcap_zstd_level: zstd level for the MCAP chunks (1-22).
    """

    section: ClassVar[str] = "ingest"
    workers: Workers
    rerun_trials: tuple[TrialRef, ...]
    mcap_compression: Literal["zstd", ""]
    mcap_zstd_level: Annotated[StrictInt, Field(ge=1, le=22)]


class SegmentParams(_Section):
    """Section `segment` of params.yaml.

    Attributes:
        modes: which modes to produce ('reference': the authors' code, quirks included;
            'corrected': plain bugs fixed; see docs/decisions.md).
        workers: worker processes (participants in parallel).
        rerun_demos: demos ('sub_01/T025') drawn in logs/segment.rrd.
        rerun_mode: the mode drawn in logs/segment.rrd.
    """

    section: ClassVar[str] = "segment"
    modes: Annotated[tuple[Mode, ...], Field(min_length=1)]
    workers: Workers
    rerun_demos: tuple[TrialRef, ...]
    rerun_mode: Mode

    @field_validator("rerun_mode")
    @classmethod
    def _drawn_mode_is_run(cls, value, info):
        modes = info.data.get("modes", MODES)
        if value not in modes:
            raise ValueError(f"must be one of the modes run {list(modes)}")
        return value


class TrainParams(_Section):
    """Section `train` of params.yaml.

    Attributes:
        protocol: 'paper' (random 19/5 participant draws, test sets may overlap) or
            'groupkfold' (disjoint test groups).
        folds: number of splits.
        train_participants: participants in each training set ('paper').
        seed: seeds the splits and every random draw of the training.
        mc_splits: Monte-Carlo validation splits per learner.
        path_max_rows: per mode, a cap on the weighted training rows of Cc; a mode not
            listed trains it on all of them (docs/decisions.md, "Train").
        arm_max_rows: per mode, a cap on the training rows of each Ra split (a random part
            of its 80%; validation keeps its 20%); a mode not listed fits on all of them.
        general_blocks: the blocks whose demos the `general` mode's learners learn from
            (Table I keeps the paper's protocol: reference and corrected learn from the
            structured block only).
        gp_active_set: rows on which Ra's hyper-parameters are fitted.
        workers: fits at once (every Monte-Carlo split of every learner, mode and fold is
            one task).
        backend: 'process' (a local pool) or 'ray' (Ray tasks: a local Ray, or the cluster
            at `ray_address`).
        ray_address: an existing Ray cluster for the 'ray' backend (null: a local one).
    """

    section: ClassVar[str] = "train"
    protocol: Literal["paper", "groupkfold"]
    folds: Count
    train_participants: Count
    seed: NonNegative
    mc_splits: Count
    path_max_rows: dict[Mode, Annotated[StrictInt, Field(ge=100)]]
    arm_max_rows: dict[Mode, Annotated[StrictInt, Field(ge=100)]]
    general_blocks: Annotated[tuple[Block, ...], Field(min_length=1)]
    gp_active_set: Count
    workers: Workers
    backend: Literal["process", "ray"]
    ray_address: RayAddress | None

    @model_validator(mode="after")
    def _address_needs_ray(self):
        if self.ray_address is not None and self.backend != "ray":
            raise ValueError(
                f"ray_address {self.ray_address!r} is used by the 'ray' backend only: "
                f"set backend: ray, or no address (backend is {self.backend!r})"
            )
        return self


class SelectParams(_Section):
    """Section `select` of params.yaml: the learned path selector.

    Attributes:
        modes: the modes that get a selector per fold (Table I and the generalisation
            report put its selection beside the paper's least-collision rule).
        inner_groups: a fold's training participants are split into this many groups;
            each group's candidate paths are generated by learners trained without it.
        inner_mc_splits: Monte-Carlo validation splits of those inner learners (the train
            stage's recipe otherwise).
        alphas: the ridge penalties the stage chooses among (with the feature set and the
            model family, per fold, on the inner groups: train/selector.py).
        seed: seeds the inner groups.
        workers: worker processes ((mode, fold, group) jobs in parallel).
    """

    section: ClassVar[str] = "select"
    modes: Annotated[tuple[Mode, ...], Field(min_length=1)]
    inner_groups: Annotated[StrictInt, Field(ge=2, le=50)]
    inner_mc_splits: Count
    alphas: Annotated[
        tuple[Annotated[StrictFloat | StrictInt, Field(gt=0)], ...], Field(min_length=1)
    ]
    seed: NonNegative
    workers: Workers


class EvaluateParams(_Section):
    """Section `evaluate` of params.yaml.

    Attributes:
        workers: worker processes ((mode, fold) jobs in parallel).
        rerun_trials: test trials drawn in logs/evaluate.rrd.
        calibration_ks: calibration demos per person (0 first: the selection as it is).
        calibration_draws: shuffles of each person's demos; calibration_seed: their seed.
    """

    section: ClassVar[str] = "evaluate"
    workers: Workers
    rerun_trials: Count
    calibration_ks: Annotated[tuple[NonNegative, ...], Field(min_length=1)]
    calibration_draws: Count
    calibration_seed: NonNegative


class HeldoutParams(_Section):
    """Section `heldout` of params.yaml: the scene-held-out protocol (docs/decisions.md,
    "Scenes nobody in training did").

    Attributes:
        mode: whose learners and selector (the train and select stages' recipes).
        folds: folds over the shared scenes and the participants together.
        seed: seeds the folds and the random baseline.
        workers: worker processes (folds and inner groups in parallel).
    """

    section: ClassVar[str] = "heldout"
    mode: PaperMode
    folds: Annotated[StrictInt, Field(ge=2, le=30)]
    seed: NonNegative
    workers: Workers


class CurveParams(_Section):
    """Section `curve` of params.yaml: the learning curve (s_HLP on unseen participants
    against the number of training participants).

    Attributes:
        mode: the two-row mode whose learners (and selector) are trained.
        sizes: training participants per point; sizes above a fold's training participants
            are skipped.
        draws: random training sets per size; draw d tests on fold d's test participants
            (d modulo the folds) and draws its training set from that fold's training ones.
        seed: seeds the draws.
        workers: worker processes ((size, draw) jobs in parallel).
    """

    section: ClassVar[str] = "curve"
    mode: PaperMode
    sizes: Annotated[tuple[Annotated[StrictInt, Field(ge=3)], ...], Field(min_length=1)]
    draws: Count
    seed: NonNegative
    workers: Workers


class OptimiserParams(_Defaulted):
    """The trajectory optimiser's settings (`deploy.optimiser`), one typed object from
    params.yaml to `deploy.sto.optimise` and the results cache's key.

    Attributes:
        samples: noisy rollouts an iteration (the lineage: 30).
        iterations: the iteration cap (the lineage: 40).
        patience: iterations without an improvement of the kept cost by more than
            `sto.IMPROVEMENT` before the search stops (the lineage: 15).
        budget_steps: simulation steps over a run's rollouts, the same for every method.
        noise: Gaussian noise, a fraction of each actuator's half range for a 0.5 s point.
        update: 'greedy' (the cheapest rollout is kept) or 'softmax' (the cost-weighted mean
            of the samples is rolled out too, and kept if it is the cheapest).
        wall_cap: a far safety cap [s] on one run's wall clock, never the budget.
    """

    defaults_at: ClassVar[tuple[str, ...]] = ("deploy", "optimiser")
    samples: Count
    iterations: Count
    patience: Count
    budget_steps: Count
    noise: Annotated[StrictFloat, Field(gt=0, le=1)]
    update: Literal["greedy", "softmax"]
    wall_cap: Annotated[StrictFloat, Field(gt=0)]


class DeployParams(_Section):
    """Section `deploy` of params.yaml.

    Attributes:
        conditions: robot experiments to run (CONDITIONS).
        scenes: scenes per condition (the first ones of the seeded sequence, so a smaller
            run is a prefix of a larger one).
        seeds: optimiser seeds per scene and method (seed index 0, 1, ...).
        seed: seeds the scene generators and the optimiser's noise.
        mode, fold: whose trained models plan HLP's initialisation.
        methods: of METHODS ('hlp', 'sto', 'corridor': optimised; 'line': not).
        optimiser: the optimiser's settings (OptimiserParams).
        speed_fraction: every method's initial sequence moves each joint at most at this
            share of its velocity limit (the optimiser's velocity headroom is its inverse).
        workers: runs at once (Ray; 0: in this process); threads: rollout threads per run;
        ray_address: an existing Ray cluster (null: a local one).
        rerun_scenes: scenes per condition drawn in logs/deploy.rrd, every method.
        power_scenes: Generalisation I scenes of the immovable-obstacle and free-corridor
            checks.
    """

    section: ClassVar[str] = "deploy"
    conditions: Annotated[
        tuple[Literal[CONDITIONS], ...], Field(min_length=1)  # type: ignore[valid-type]
    ]
    scenes: Annotated[StrictInt, Field(ge=1, le=100_000)]
    seeds: Annotated[StrictInt, Field(ge=1, le=1000)]
    seed: NonNegative
    mode: PaperMode
    fold: NonNegative
    methods: Annotated[tuple[Literal[METHODS], ...], Field(min_length=1)]  # type: ignore[valid-type]
    optimiser: OptimiserParams
    speed_fraction: Annotated[StrictFloat, Field(gt=0, le=1)]
    workers: Annotated[StrictInt, Field(ge=0, le=4096)]
    threads: Annotated[StrictInt, Field(ge=1, le=64)]
    ray_address: RayAddress | None
    rerun_scenes: NonNegative
    power_scenes: NonNegative

    @model_validator(mode="after")
    def _address_needs_workers(self):
        if self.ray_address is not None and self.workers == 0:
            raise ValueError(
                "workers 0 runs every run in this process, so ray_address "
                f"{self.ray_address!r} would not be used: give workers >= 1 or no address"
            )
        return self


class DataParams(_Section):
    """Section `data` of params.yaml.

    Attributes:
        source: the dataset as distributed: a zip or an unpacked folder, or a list of them
            (a dataset delivered in parts).
        root: the folder that holds the sources (the ingest stage's DVC dependency).
    """

    section: ClassVar[str] = "data"
    source: StrictStr | Annotated[tuple[StrictStr, ...], Field(min_length=1)]
    root: StrictStr

    @property
    def sources(self) -> list[str]:
        return [self.source] if isinstance(self.source, str) else list(self.source)
