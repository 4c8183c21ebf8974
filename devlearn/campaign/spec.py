"""Campaign files: a TOML grid (oracle x optimizers x schedules x cases x seeds) and its execution.

A campaign file has four tables; every key is checked (an unknown key is a one-line
:class:`~devlearn.errors.ConfigError` naming the field and the accepted keys)::

    [campaign]                        # what it is
    name = "paper_fig7"
    description = "..."

    [grid]                            # what determines the records
    oracle = "synthetic"
    oracle_options = {}
    cases = ["case1", "case2", "case3", "case4"]
    seeds = 10                        # 0..9, or an explicit list [0, 3, 7]
    iterations = 300                  # and/or evaluations = 9200
    fall_penalty = 2.0
    motor_space_mode = "scaled"

    [[grid.optimizers]]               # one table per optimizer (registry name, optional label)
    name = "hill-climber"
    options = {}

    [[grid.schedules]]                # default: the paper's gradient clock
    name = "gradient"

    objectives = { names = ["distance", "energy"], combine = "weighted", weights = [1, 0.002] }
                                      # default: the distance alone (devlearn.objectives)
    [[grid.curricula]]                # objective schedules; default: one fixed task
    name = "trolley-withdrawal"

    [[grid.variants]]                 # oracle variants: a label and the oracle options it changes
    label = "tip-first"               # (the release order, the trolley's lead, noise while learning)
    oracle_options = { release_order = "tip-first" }

    [analysis]                        # what the report tests, declared before the first run
    ...                               # (devlearn.campaign.analysis: comparisons, re-evaluation)

    [execution]                       # how it runs (never changes the records)
    executor = "local"                # "local" (loky pool, or in-process with workers = 1), "dask", or "gather"
                                      # (the parallel runs' batches as one oracle call: a batched backend's lockstep)
    workers = 2                       # processes evaluating batches (LocalCluster size for dask); default: one per CPU
    parallel_runs = 1                 # runs driven at once, sharing the workers
    chunks = 0                        # chunks per batch; 0 = one per worker
    scheduler = ""                    # dask only: address of a running scheduler ("" = LocalCluster)

    [profiles.smoke]                  # named sizes chosen with --profile (the default is "paper")
    seeds = 2
    iterations = 3
    optimizer_options = { hill-climber = { initial_samples = 10, batch_size = 5 } }

A profile may set any ``[grid]`` key except the optimizer, schedule, curriculum and variant lists;
``oracle_options`` is merged over the grid's, ``optimizer_options`` / ``schedule_options`` /
``curriculum_options`` / ``variant_options`` are merged over the options of the optimizer /
schedule / curriculum / variant with that label, and ``execution`` over ``[execution]``.

A **variant** is a set of oracle options merged over the grid's for its runs: an axis of the grid
like the others, so that what differs between two arms of a comparison (the release order, the
trolley's lead, noise while learning) lives in one campaign directory, one dataset and one set of
declared tests. The profile
``paper`` is always accepted: it is the ``[grid]`` itself, plus ``[profiles.paper]`` if present.

Every run is a :class:`~devlearn.run.RunConfig`. Its seed is the grid seed and its ``run_key`` is
a stable 32-bit hash of its cell (optimizer label, schedule label, case, and the curriculum and
variant labels when the grid lists them), so every cell draws
independent streams (the samples compared by the report's tests are independent), and adding an
optimizer or a case to a grid changes no other run's records.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from .. import registry
from ..errors import ConfigError
from ..executors import default_workers
from ..maturation import CASES
from ..run import RunConfig, build, check_config
from ..seeding import check_seed

DEFAULT_PROFILE = "paper"
MAX_RUNS = 10_000  # the largest grid run without --max-runs (Campaign.check_size)
EXECUTORS = ("local", "dask", "gather")

_TOP_KEYS = ("campaign", "grid", "analysis", "execution", "profiles")
_CAMPAIGN_KEYS = ("name", "description")
_GRID_KEYS = ("oracle", "oracle_options", "cases", "seeds", "iterations", "evaluations", "fall_penalty",
              "motor_space_mode", "objectives", "optimizers", "schedules", "curricula", "variants")
_COMPONENT_KEYS = ("name", "label", "options")
_EXECUTION_KEYS = ("executor", "workers", "parallel_runs", "chunks", "scheduler")
_VARIANT_KEYS = ("label", "oracle_options", "description")
_PROFILE_KEYS = tuple(k for k in _GRID_KEYS if k not in ("optimizers", "schedules", "curricula", "variants")) + (
    "optimizer_options", "schedule_options", "curriculum_options", "variant_options", "execution")
_LABEL = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


def check_keys(table: Any, accepted: tuple[str, ...], where: str) -> dict:
    """``table`` if it is a table whose every key is ``accepted``, else one ConfigError naming it."""
    if not isinstance(table, dict):
        raise ConfigError(where, f"must be a table, got {type(table).__name__}")
    for key in table:
        if key not in accepted:
            raise ConfigError(f"{where} key {key!r}", "unknown key", accepted)
    return table


_check_keys = check_keys


def unique_label(label: Any, seen: set[str], where: str, what: str = "entry") -> str:
    """``label`` if it is a file-safe label not in ``seen`` (then added), else one ConfigError: a
    label names a directory, a dataset partition and a cell of the declared tests."""
    if not isinstance(label, str) or not _LABEL.match(label):
        raise ConfigError(where, f"invalid label {label!r}", "letters, digits, '.', '_', '-'")
    if label in seen:
        raise ConfigError(where, f"duplicate label {label!r}", f"a distinct label per {what}")
    seen.add(label)
    return label


def merge_options(base: dict, over: dict) -> dict:
    """``over`` merged into a copy of ``base``, tables key by key: a profile's or a variant's options
    over the grid's (what a run of that cell is given, also for a reader of its record)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = merge_options(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


@dataclass(frozen=True)
class Execution:
    """How a campaign runs. None of it changes a record (see :mod:`devlearn.seeding`)."""

    executor: str = "local"
    workers: int = dataclasses.field(default_factory=default_workers)
    parallel_runs: int = 1
    chunks: int = 0
    scheduler: str = ""

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise ConfigError("execution executor", f"unknown executor {self.executor!r}", EXECUTORS)
        for name in ("workers", "parallel_runs"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"execution {name}", f"must be an integer >= 1, got {v!r}")
        if isinstance(self.chunks, bool) or not isinstance(self.chunks, int) or self.chunks < 0:
            raise ConfigError("execution chunks", f"must be an integer >= 0 (0: one per worker), got {self.chunks!r}")
        if not isinstance(self.scheduler, str):
            raise ConfigError("execution scheduler", f"must be a string address, got {self.scheduler!r}")
        if self.scheduler and self.executor != "dask":
            raise ConfigError("execution scheduler", "is only used with executor = \"dask\"", "\"\" or executor = \"dask\"")

    def replace(self, **changes: Any) -> "Execution":
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Component:
    """An optimizer or schedule of the grid: registry name, label (unique, file-safe), options."""

    name: str
    label: str
    options: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "label": self.label, "options": copy.deepcopy(self.options)}


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: its id (also its directory name), its cell and its config."""

    run_id: str
    optimizer: str  # optimizer label (a partition of the dataset)
    schedule: str  # schedule label
    case: str
    seed: int
    config: RunConfig
    curriculum: str | None = None  # curriculum label; None: the grid has no curriculum axis
    variant: str | None = None  # variant label; None: the grid has no variant axis

    def axis(self, name: str) -> str | None:
        """The run's label on one axis of the grid (``optimizer``, ``schedule``, ``curriculum``,
        ``variant``, ``case``), None where the grid has no such axis."""
        if name not in AXES:
            raise KeyError(name)
        return getattr(self, name)


AXES = ("optimizer", "schedule", "curriculum", "variant", "case")  # the axes of a cell, in run-id order


def _cell_key(optimizer: str, schedule: str, case: str, curriculum: str | None = None, variant: str | None = None) -> int:
    parts = [optimizer, schedule, *([curriculum] if curriculum is not None else []),
             *([f"variant={variant}"] if variant is not None else []), case]
    digest = hashlib.sha256("/".join(parts).encode()).digest()
    return int.from_bytes(digest[:4], "big")


@dataclass(frozen=True)
class Variant:
    """An oracle variant of the grid: its label (unique, file-safe) and the oracle options it merges
    over the grid's."""

    label: str
    oracle_options: dict[str, Any] = field(default_factory=dict)
    description: str = ""

    def to_json(self) -> dict[str, Any]:
        return {"label": self.label, "oracle_options": copy.deepcopy(self.oracle_options),
                **({"description": self.description} if self.description else {})}


@dataclass(frozen=True)
class Campaign:
    """A resolved campaign: one profile applied, every value checked."""

    name: str
    description: str
    profile: str
    oracle: str
    oracle_options: dict[str, Any]
    cases: tuple[str, ...]
    seeds: tuple[int, ...]
    iterations: int | None
    evaluations: int | None
    fall_penalty: float | None  # None: the oracle's fitness_scale
    motor_space_mode: str
    optimizers: tuple[Component, ...]
    schedules: tuple[Component, ...]
    execution: Execution
    source: str = ""
    profiles: tuple[str, ...] = (DEFAULT_PROFILE,)
    objectives: dict[str, Any] = field(default_factory=dict)
    curricula: tuple[Component, ...] | None = None  # None: no curriculum axis (one fixed task)
    variants: tuple[Variant, ...] | None = None  # None: no variant axis (the grid's oracle options alone)
    analysis: Any = None  # the declared analysis (devlearn.campaign.analysis.Analysis), None when none is declared

    def grid(self) -> dict[str, Any]:
        """Everything that determines the records (what a campaign directory is checked against)."""
        return {
            "oracle": self.oracle, "oracle_options": copy.deepcopy(self.oracle_options), "cases": list(self.cases),
            "seeds": list(self.seeds), "iterations": self.iterations, "evaluations": self.evaluations,
            "fall_penalty": self.fall_penalty, "motor_space_mode": self.motor_space_mode,
            "optimizers": {c.label: c.to_json() for c in self.optimizers},
            "schedules": {c.label: c.to_json() for c in self.schedules},
            **({"objectives": copy.deepcopy(self.objectives)} if self.objectives else {}),
            **({"curricula": {c.label: c.to_json() for c in self.curricula}} if self.curricula is not None else {}),
            **({"variants": {v.label: v.to_json() for v in self.variants}} if self.variants is not None else {}),
        }

    @property
    def n_runs(self) -> int:
        """How many runs the grid makes, counted from its axes (no run is built to count them)."""
        curricula = len(self.curricula) if self.curricula is not None else 1
        variants = len(self.variants) if self.variants is not None else 1
        return len(self.optimizers) * len(self.schedules) * curricula * variants * len(self.cases) * len(self.seeds)

    def size_text(self) -> str:
        """The axes whose product is :attr:`n_runs`, e.g. ``1 optimizer x 1 schedule x 5 cases x 3 seeds``."""
        axes = [("optimizer", len(self.optimizers)), ("schedule", len(self.schedules))]
        if self.curricula is not None:
            axes.append(("curriculum", len(self.curricula)))
        if self.variants is not None:
            axes.append(("variant", len(self.variants)))
        axes += [("case", len(self.cases)), ("seed", len(self.seeds))]
        return " x ".join(f"{n} {_plural(kind) if n != 1 else kind}" for kind, n in axes)

    def check_size(self, max_runs: int | None = MAX_RUNS) -> None:
        """Refuse a grid of more than ``max_runs`` runs (None: no limit), from its axes alone: building,
        recording and checking a run costs about 0.1 ms, so a grid of 500,000 runs spends a minute
        before its first run starts, and is more often a typo (``seeds = 100000``) than a plan."""
        n = self.n_runs
        if max_runs is not None and n > max_runs:
            raise ConfigError(f"{self.source or 'campaign'}", f"the grid makes {n} runs ({self.size_text()}), more "
                              f"than the limit of {max_runs}", f"--max-runs {n} (max_runs={n} in Python) to make "
                              "them all, or a smaller grid")

    def runs(self) -> list[RunSpec]:
        """Every run of the grid, in a fixed order (optimizer, schedule, curriculum, variant, case,
        seed). The curriculum and variant labels are in the run id and cell key only when the grid
        lists them, so a grid without them keeps the ids and streams of earlier versions."""
        return list(self._runs(self.seeds))

    def _runs(self, seeds: tuple[int, ...]) -> Iterator[RunSpec]:
        curricula = self.curricula if self.curricula is not None else (None,)
        variants = self.variants if self.variants is not None else (None,)
        for opt, sch, cur, var in itertools.product(self.optimizers, self.schedules, curricula, variants):
            oracle_options = (self.oracle_options if var is None else merge_options(self.oracle_options, var.oracle_options))
            middle = "__".join([sch.label, *([cur.label] if cur is not None else []),
                                *([var.label] if var is not None else [])])
            for case in self.cases:
                key = _cell_key(opt.label, sch.label, case, None if cur is None else cur.label,
                                None if var is None else var.label)
                for seed in seeds:
                    cfg = RunConfig(
                        oracle=self.oracle, optimizer=opt.name, schedule=sch.name, case=case,
                        iterations=self.iterations, evaluations=self.evaluations, seed=seed,
                        oracle_options=copy.deepcopy(oracle_options),
                        optimizer_options=copy.deepcopy(opt.options), schedule_options=copy.deepcopy(sch.options),
                        fall_penalty=self.fall_penalty, motor_space_mode=self.motor_space_mode, run_key=(key,),
                        objectives=copy.deepcopy(self.objectives),
                        curriculum="fixed" if cur is None else cur.name,
                        curriculum_options={} if cur is None else copy.deepcopy(cur.options),
                    )
                    yield RunSpec(f"{opt.label}__{middle}__{case}__seed{seed}", opt.label, sch.label, case, seed, cfg,
                                  None if cur is None else cur.label, None if var is None else var.label)

    def cells(self) -> Iterator[RunSpec]:
        """One run of each cell (optimizer, schedule, curriculum, variant, case), with the first seed: what the
        checks build, since a cell's runs differ only in their seed (checked by the seeds' parser)."""
        return self._runs(self.seeds[:1])

    def validate(self) -> None:
        """Build every distinct (optimizer, schedule, case) once: bad options fail before any run starts."""
        for spec in self.cells():
            try:
                build(spec.config)
            except ConfigError as exc:
                raise ConfigError(f"{self.source or 'campaign'}: run {spec.run_id}", str(exc)) from None

    def labels(self, axis: str) -> list[str]:
        """The labels of one axis of the grid, in the file's order ([] when the grid has no such axis)."""
        comps: dict[str, Any] = {"optimizer": self.optimizers, "schedule": self.schedules,
                                 "curriculum": self.curricula or (), "variant": self.variants or ()}
        if axis == "case":
            return list(self.cases)
        return [c.label for c in comps[axis]]

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "description": self.description, "profile": self.profile,
                "source": self.source, "grid": self.grid(), "execution": self.execution.to_json(),
                **({"analysis": self.analysis.to_json()} if self.analysis is not None else {})}


def _plural(kind: str) -> str:
    return "curricula" if kind == "curriculum" else f"{kind}s"


def _registered(reg: registry.Registry, name: str, where: str) -> None:
    """An unknown name is the registry's ConfigError (listing the registered names), naming the file
    and the table it is in."""
    try:
        reg.get(name)
    except ConfigError as exc:
        raise ConfigError(where, exc.problem, exc.accepted) from None


def _component_list(raw: Any, kind: str, reg: registry.Registry, where: str, default: list | None) -> list[dict]:
    if raw is None:
        if default is None:
            raise ConfigError(f"{where}", f"needs at least one [[grid.{_plural(kind)}]] table")
        raw = default
    if not isinstance(raw, list) or not raw:
        raise ConfigError(where, f"must be a non-empty array of tables [[grid.{_plural(kind)}]]")
    out: list[dict] = []
    labels: set[str] = set()
    for i, item in enumerate(raw):
        w = f"{where}[{i}]"
        _check_keys(item, _COMPONENT_KEYS, w)
        name = item.get("name")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{w} name", f"a {kind} registry name is required", reg.names(with_prefixes=True))
        _registered(reg, name, f"{w} name")
        label = unique_label(item.get("label", re.sub(r"[^A-Za-z0-9._-]", "-", name)), labels, f"{w} label")
        options = item.get("options", {})
        if not isinstance(options, dict):
            raise ConfigError(f"{w} options", "must be a table")
        out.append({"name": name, "label": label, "options": options})
    return out


def _variant_list(raw: Any, where: str) -> list[dict]:
    """The grid's variants: each a label and the oracle options it merges over the grid's."""
    if raw is None:
        return []
    if not isinstance(raw, list) or not raw:
        raise ConfigError(where, "must be a non-empty array of tables [[grid.variants]]")
    out: list[dict] = []
    labels: set[str] = set()
    for i, item in enumerate(raw):
        w = f"{where}[{i}]"
        _check_keys(item, _VARIANT_KEYS, w)
        label = unique_label(item.get("label"), labels, f"{w} label", "variant")
        options = item.get("oracle_options", {})
        if not isinstance(options, dict):
            raise ConfigError(f"{w} oracle_options", "must be a table")
        description = item.get("description", "")
        if not isinstance(description, str):
            raise ConfigError(f"{w} description", f"must be a string, got {description!r}")
        out.append({"label": label, "oracle_options": options, "description": description})
    return out


def _drop_variant_options(variants: list[dict]) -> None:
    """Another oracle than the file's (a smoke profile's synthetic stand-in): the variants keep their
    labels, so the axis is still exercised, and drop the options written for the file's oracle."""
    for v in variants:
        v["oracle_options"] = {}


def _seeds(raw: Any, where: str) -> tuple[int, ...]:
    if isinstance(raw, int) and not isinstance(raw, bool):
        if raw < 1:
            raise ConfigError(where, f"must be >= 1 (a count) or a list of seeds, got {raw}")
        return tuple(range(raw))
    if isinstance(raw, list) and raw and all(isinstance(s, int) and not isinstance(s, bool) for s in raw):
        for s in raw:
            check_seed(s, where)  # the rule of a run's seed, before any run is written
        if len(set(raw)) != len(raw):
            raise ConfigError(where, f"duplicate seeds in {raw}")
        return tuple(raw)
    raise ConfigError(where, f"expected a count >= 1 or a non-empty list of integers >= 0, got {raw!r}")


def parse_campaign(
    data: dict, *, profile: str | None = None, source: str = "campaign",
    oracle: str | None = None, oracle_options: dict[str, Any] | None = None,
) -> Campaign:
    """Resolve a parsed TOML document (a dict) with one profile applied.

    ``oracle`` / ``oracle_options`` override the file (the command line's ``--oracle`` and
    ``--oracle-opt``). Options written for one oracle are dropped when a profile or an override
    switches to another oracle."""
    _check_keys(data, _TOP_KEYS, source)
    file_grid = data.get("grid", {}) if isinstance(data.get("grid", {}), dict) else {}
    file_cases, file_oracle = file_grid.get("cases", list(CASES)), file_grid.get("oracle")
    meta = _check_keys(data.get("campaign", {}), _CAMPAIGN_KEYS, f"{source}: [campaign]")
    grid = dict(_check_keys(data.get("grid", {}), _GRID_KEYS, f"{source}: [grid]"))
    execution = dict(_check_keys(data.get("execution", {}), _EXECUTION_KEYS, f"{source}: [execution]"))
    profiles = _check_keys(data.get("profiles", {}), tuple(data.get("profiles", {})), f"{source}: [profiles]")
    names = tuple(dict.fromkeys([*profiles, DEFAULT_PROFILE]))
    profile = profile or DEFAULT_PROFILE
    if profile not in names:
        raise ConfigError("--profile", f"{source} has no profile {profile!r}", names)

    optimizers = _component_list(grid.pop("optimizers", None), "optimizer", registry.optimizers,
                                 f"{source}: [[grid.optimizers]]", None)
    schedules = _component_list(grid.pop("schedules", None), "schedule", registry.schedules,
                                f"{source}: [[grid.schedules]]", [{"name": "gradient"}])
    has_curricula = "curricula" in grid
    curricula = _component_list(grid.pop("curricula", None), "curriculum", registry.curricula,
                                f"{source}: [[grid.curricula]]", [{"name": "fixed"}])
    has_variants = "variants" in grid
    variants = _variant_list(grid.pop("variants", None), f"{source}: [[grid.variants]]")
    # checked in every profile, the one chosen or not: a typo in a profile not run today is still a typo
    for name in profiles:
        _check_keys(profiles[name], _PROFILE_KEYS, f"{source}: [profiles.{name}]")
    if profile in profiles:
        over = dict(_check_keys(profiles[profile], _PROFILE_KEYS, f"{source}: [profiles.{profile}]"))
        if "oracle" in over and over["oracle"] != grid.get("oracle"):
            grid["oracle_options"] = {}
            _drop_variant_options(variants)
        for key, comps, field_ in (("optimizer_options", optimizers, "options"), ("schedule_options", schedules, "options"),
                                   ("curriculum_options", curricula, "options"),
                                   ("variant_options", variants, "oracle_options")):
            per = _check_keys(over.pop(key, {}), tuple(c["label"] for c in comps), f"{source}: [profiles.{profile}.{key}]")
            for c in comps:
                if c["label"] in per:
                    if not isinstance(per[c["label"]], dict):
                        raise ConfigError(f"{source}: [profiles.{profile}.{key}] {c['label']}", "must be a table")
                    c[field_] = merge_options(c[field_], per[c["label"]])
        if "execution" in over:
            execution = merge_options(execution, _check_keys(over.pop("execution"), _EXECUTION_KEYS,
                                                      f"{source}: [profiles.{profile}.execution]"))
        if "oracle_options" in over:
            extra = over.pop("oracle_options")
            if not isinstance(extra, dict) or not isinstance(grid.get("oracle_options", {}), dict):
                raise ConfigError(f"{source}: [profiles.{profile}] oracle_options", "must be a table")
            grid["oracle_options"] = merge_options(grid.get("oracle_options", {}), extra)
        grid.update(over)
    if oracle is not None and oracle != grid.get("oracle"):
        grid["oracle"], grid["oracle_options"] = oracle, {}
        _drop_variant_options(variants)
    if oracle_options:
        grid["oracle_options"] = merge_options(grid.get("oracle_options", {}), oracle_options)

    where = f"{source}: [grid]"
    oracle = grid.get("oracle")
    if not isinstance(oracle, str):
        raise ConfigError(f"{where} oracle", "an oracle registry name is required", registry.oracles.names())
    _registered(registry.oracles, oracle, f"{where} oracle")
    oracle_options = grid.get("oracle_options", {})
    if not isinstance(oracle_options, dict):
        raise ConfigError(f"{where} oracle_options", "must be a table")
    cases = grid.get("cases", list(CASES))
    if not isinstance(cases, list) or not cases or not all(isinstance(c, str) for c in cases):
        raise ConfigError(f"{where} cases", f"must be a non-empty list of case names, got {cases!r}", sorted(CASES))
    if len(set(cases)) != len(cases):
        raise ConfigError(f"{where} cases", f"duplicate cases in {cases}")
    seeds = _seeds(grid.get("seeds", 1), f"{where} seeds")
    iterations, evaluations = grid.get("iterations"), grid.get("evaluations")
    fall_penalty = grid.get("fall_penalty")
    mode = grid.get("motor_space_mode", "scaled")
    objectives = grid.get("objectives", {})
    if not isinstance(objectives, dict):
        raise ConfigError(f"{where} objectives", "must be a table", "e.g. { names = [\"distance\", \"energy\"], ... }")
    name = meta.get("name", Path(source).stem)
    description = meta.get("description", "")
    for k, v in (("name", name), ("description", description)):
        if not isinstance(v, str):
            raise ConfigError(f"{source}: [campaign] {k}", f"must be a string, got {v!r}")
    try:
        exe = Execution(**execution)
    except TypeError as exc:
        raise ConfigError(f"{source}: [execution]", str(exc)) from None
    campaign = Campaign(
        name=name, description=description, profile=profile, oracle=oracle, oracle_options=oracle_options,
        cases=tuple(cases), seeds=seeds, iterations=iterations, evaluations=evaluations,
        fall_penalty=fall_penalty, motor_space_mode=mode,
        optimizers=tuple(Component(**c) for c in optimizers), schedules=tuple(Component(**c) for c in schedules),
        execution=exe, source=source, profiles=names, objectives=objectives,
        curricula=tuple(Component(**c) for c in curricula) if has_curricula else None,
        variants=tuple(Variant(**v) for v in variants) if has_variants else None,
    )
    if "analysis" in data:
        from .analysis import parse_analysis  # the declarations read the grid's axes and labels

        campaign = dataclasses.replace(campaign, analysis=parse_analysis(
            data["analysis"], campaign, f"{source}: [analysis]",
            tuple(c for c in file_cases if isinstance(c, str)) if isinstance(file_cases, list) else (),
            other_oracle=campaign.oracle != file_oracle))
    for spec in campaign.cells():  # the run's own checks, on every cell: no copy of them here
        try:
            check_config(spec.config)
        except ConfigError as exc:
            raise ConfigError(f"{where} (run {spec.run_id})", str(exc)) from None
    return campaign


def load_campaign(
    path: str | Path, *, profile: str | None = None, oracle: str | None = None,
    oracle_options: dict[str, Any] | None = None,
) -> Campaign:
    """Read and resolve a campaign file (see the module docstring)."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ConfigError("campaign file", f"not found: {p}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("campaign file", f"{p} is not valid TOML ({exc})") from None
    return parse_campaign(data, profile=profile, source=str(p), oracle=oracle, oracle_options=oracle_options)


__all__ = ["AXES", "Campaign", "Component", "Execution", "RunSpec", "Variant", "load_campaign", "merge_options", "parse_campaign",
           "DEFAULT_PROFILE", "MAX_RUNS"]
