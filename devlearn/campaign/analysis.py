"""A campaign's declared analysis: the tests its report runs and the re-evaluation they read.

A comparison's tests are declared in its campaign file **before the first run**, so that the
report runs exactly those and nothing chosen after seeing the data passes for a finding. The
record of the campaign (``campaign.json``) keeps the declaration as first written; a later edit is
kept as an amendment that names how many runs had finished (:mod:`.directory`), and the report
lists its tests as exploratory. Every key is checked, as everywhere in a campaign file::

    [analysis]
    alpha = 0.05                        # each family's level, Holm within the family
    power = 0.8                         # the power of the "could detect from A12 ..." lines

    [[analysis.comparisons]]
    name = "order"                      # the comparison's name; its family by default
    family = "order"                    # Holm's correction runs over every test of one family
    family_by = ["case"]                # optional: one family per label of these axes ("order/case1", ...)
    metrics = ["fall_share", "iterations_to:0.1", "reeval:noise"]   # devlearn.campaign.measures
    a = { variant = "paper" }           # cell selectors: the axes they name, the labels they fix (a list
                                        # of labels: each of them against each of the other side's)
    b = { variant = "tip-first" }
    only = { case = ["case1"] }         # optional: restrict the other axes
    margin = 0.14                       # optional: equivalence when A12 lies within 0.5 +/- 0.14 (TOST)

    [[analysis.comparisons]]
    name = "optimizers"
    pairwise = "optimizer"              # every pair of labels of one axis, instead of a and b
    metrics = ["final_best"]

    [[analysis.friedman]]               # across cells: Friedman and a critical-difference diagram
    metric = "reeval:noise"
    treatments = "optimizer"            # blocks: every other axis x seed

    [analysis.reevaluation]             # devlearn reevaluate: each run's best, re-scored
    rollouts = 10                       # K keyed rollouts per condition (default for each)
    points = ["best", "recommendation"] # the optimizer's own recommendation too, where it has one
    [[analysis.reevaluation.conditions]]
    label = "noise"
    oracle_options = { init_qpos_noise = 0.01 }
    [[analysis.reevaluation.conditions]]
    label = "jitter"
    jitter = 1e-6                       # parameter jitter, a fraction of each parameter's range
    rollouts = 20

**Pairing rule.** ``a`` and ``b`` name the same axes. A test compares the runs (seeds) of a cell
matching ``a`` with those of the cell matching ``b`` that agrees with it on every other axis: one
test per metric and per combination of the other axes' labels (``only`` restricts those). With
``pairwise = AXIS``, every pair of that axis's labels is such an ``a``/``b``. The axes are
``optimizer``, ``schedule``, ``curriculum`` and ``variant`` (where the grid has them) and ``case``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..errors import ConfigError
from .measures import Measure, parse_measure
from .spec import check_keys, unique_label

if TYPE_CHECKING:
    from .spec import Campaign

_ANALYSIS_KEYS = ("alpha", "power", "comparisons", "friedman", "reevaluation")
_COMPARISON_KEYS = ("name", "family", "family_by", "metrics", "a", "b", "pairwise", "only", "margin", "description")
_FRIEDMAN_KEYS = ("name", "metric", "treatments", "only")
_REEVAL_KEYS = ("rollouts", "points", "conditions")
_CONDITION_KEYS = ("label", "oracle_options", "rollouts", "jitter", "description")
POINTS = ("best", "recommendation")
MAX_ROLLOUTS = 1000  # per condition and point: a re-evaluation of more is a typo more often than a plan


_table = check_keys


def _tables(raw: Any, where: str) -> list:
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise ConfigError(where, "must be an array of tables")
    return raw


def _label(raw: Any, where: str) -> str:
    if not isinstance(raw, str) or not raw or not raw.replace("-", "").replace("_", "").replace(".", "").isalnum():
        raise ConfigError(where, f"must be a label (letters, digits, '.', '_', '-'), got {raw!r}")
    return raw


@dataclass(frozen=True)
class Condition:
    """A re-evaluation condition: oracle options merged over the run's, parameter jitter, and how
    many keyed rollouts it takes."""

    label: str
    oracle_options: dict[str, Any] = field(default_factory=dict)
    rollouts: int = 1
    jitter: float = 0.0  # each parameter moved by up to this fraction of its range, uniformly
    description: str = ""

    def to_json(self) -> dict[str, Any]:
        return {"label": self.label, "oracle_options": dict(self.oracle_options), "rollouts": self.rollouts,
                "jitter": self.jitter, **({"description": self.description} if self.description else {})}


@dataclass(frozen=True)
class Reevaluation:
    """What ``devlearn reevaluate`` scores for every finished run: ``points`` under ``conditions``."""

    conditions: tuple[Condition, ...]
    points: tuple[str, ...] = ("best",)

    def condition(self, label: str) -> Condition:
        for c in self.conditions:
            if c.label == label:
                return c
        raise KeyError(label)

    def to_json(self) -> dict[str, Any]:
        return {"points": list(self.points), "conditions": [c.to_json() for c in self.conditions]}


@dataclass(frozen=True)
class Comparison:
    """A declared comparison (see the module docstring): which cells, which measures, which family."""

    name: str
    family: str
    metrics: tuple[Measure, ...]
    a: dict[str, str | tuple[str, ...]] = field(default_factory=dict)
    b: dict[str, str | tuple[str, ...]] = field(default_factory=dict)
    pairwise: str | None = None
    only: dict[str, tuple[str, ...]] = field(default_factory=dict)
    margin: float | None = None  # equivalence when A12 lies within 0.5 +/- margin
    description: str = ""
    family_by: tuple[str, ...] = ()  # axes whose labels split the family ("maturation/cma", ...)

    def family_of(self, cell: dict[str, str]) -> str:
        """The family of a test of ``cell`` (either side: the family axes are never the compared ones)."""
        return "/".join([self.family, *(cell[ax] for ax in self.family_by if ax in cell)])

    def pairs(self, labels: dict[str, list[str]]) -> list[tuple[dict[str, str], dict[str, str]]]:
        """Every (cell A, cell B) this comparison tests, each a full {axis: label}, given the grid's
        labels per axis (a resolved campaign's, or a report's present cells)."""
        axes = [ax for ax, ls in labels.items() if ls]
        if self.pairwise is not None:
            values = [v for v in labels.get(self.pairwise, []) if v in self.only.get(self.pairwise, (v,))]
            sides = [({self.pairwise: x}, {self.pairwise: y}) for x, y in itertools.combinations(values, 2)]
        else:  # a list of labels on a side: each of them against each of the other side's
            sides = [(x, y) for x in _expand(self.a) for y in _expand(self.b) if x != y]
        out = []
        for a, b in sides:
            fixed = set(a)
            if any(a[ax] not in labels.get(ax, []) or b[ax] not in labels.get(ax, []) for ax in fixed):
                continue  # a cell this profile's grid lacks
            free = [ax for ax in axes if ax not in fixed]
            choices = [[v for v in labels[ax] if v in self.only.get(ax, (v,))] for ax in free]
            for combo in itertools.product(*choices):
                rest = dict(zip(free, combo))
                out.append(({**rest, **a}, {**rest, **b}))
        return out

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "family": self.family, "metrics": [m.name for m in self.metrics],
                **({"a": _json_selector(self.a), "b": _json_selector(self.b)} if self.pairwise is None
                   else {"pairwise": self.pairwise}),
                **({"only": {k: list(v) for k, v in self.only.items()}} if self.only else {}),
                **({"margin": self.margin} if self.margin is not None else {}),
                **({"description": self.description} if self.description else {}),
                **({"family_by": list(self.family_by)} if self.family_by else {})}


def _json_selector(sel: dict[str, str | tuple[str, ...]]) -> dict[str, str | list[str]]:
    return {k: v if isinstance(v, str) else list(v) for k, v in sel.items()}


@dataclass(frozen=True)
class FriedmanTest:
    """Friedman's test and a critical-difference diagram of one axis's labels on one measure, the
    blocks being every other axis's cells x seeds."""

    name: str
    metric: Measure
    treatments: str
    only: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "metric": self.metric.name, "treatments": self.treatments,
                **({"only": {k: list(v) for k, v in self.only.items()}} if self.only else {})}


@dataclass(frozen=True)
class Analysis:
    """A campaign's declared analysis."""

    comparisons: tuple[Comparison, ...] = ()
    friedman: tuple[FriedmanTest, ...] = ()
    reevaluation: Reevaluation | None = None
    alpha: float = 0.05
    power: float = 0.8

    @property
    def measures(self) -> tuple[Measure, ...]:
        """Every measure the declared tests read, once each, in declaration order."""
        seen: dict[str, Measure] = {}
        for c in self.comparisons:
            for m in c.metrics:
                seen.setdefault(m.name, m)
        for f in self.friedman:
            seen.setdefault(f.metric.name, f.metric)
        return tuple(seen.values())

    def to_json(self) -> dict[str, Any]:
        return {"alpha": self.alpha, "power": self.power, "comparisons": [c.to_json() for c in self.comparisons],
                "friedman": [f.to_json() for f in self.friedman],
                **({"reevaluation": self.reevaluation.to_json()} if self.reevaluation is not None else {})}


def _axes(campaign: Campaign) -> dict[str, list[str]]:
    return {ax: campaign.labels(ax) for ax in ("optimizer", "schedule", "curriculum", "variant", "case")}


def _selector(raw: Any, known: dict[str, set[str]], where: str) -> dict[str, str | tuple[str, ...]]:
    sel = _table(raw, tuple(known), where)
    if not sel:
        raise ConfigError(where, "must name at least one axis", tuple(known))
    out: dict[str, str | tuple[str, ...]] = {}
    for ax, v in sel.items():
        vs = v if isinstance(v, list) and v else [v]
        for one in vs:
            if not isinstance(one, str) or one not in known[ax]:
                raise ConfigError(f"{where} {ax}", f"unknown label {one!r}", sorted(known[ax]))
        out[ax] = v if isinstance(v, str) else tuple(v)
    return out


def _expand(sel: dict[str, str | tuple[str, ...]]) -> list[dict[str, str]]:
    """The single cells a selector names: a list of labels on an axis names each of them."""
    axes = list(sel)
    choices = [[v] if isinstance(v, str) else list(v) for v in sel.values()]
    return [dict(zip(axes, combo)) for combo in itertools.product(*choices)]


def _only(raw: Any, known: dict[str, set[str]], where: str) -> dict[str, tuple[str, ...]]:
    only = _table(raw, tuple(known), where)
    out = {}
    for ax, vs in only.items():
        vs = [vs] if isinstance(vs, str) else vs
        if not isinstance(vs, list) or not vs or any(v not in known[ax] for v in vs):
            raise ConfigError(f"{where} {ax}", f"must be a label or a list of labels of the axis, got {vs!r}",
                              sorted(known[ax]))
        out[ax] = tuple(vs)
    return out


def _margin(raw: Any, where: str) -> float | None:
    if raw is None:
        return None
    if isinstance(raw, (int, float)) and not isinstance(raw, bool) and 0 < raw < 0.5:
        return float(raw)
    raise ConfigError(where, f"must be a half-width of A12 around 0.5 in (0, 0.5), got {raw!r}",
                      "e.g. 0.14 (equivalence when A12 lies within [0.36, 0.64])")


def _probability(raw: Any, where: str, default: float) -> float:
    v = default if raw is None else raw
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < 1:
        raise ConfigError(where, f"must be a number in (0, 1), got {raw!r}")
    return float(v)


def _rollouts(raw: Any, where: str, default: int) -> int:
    v = default if raw is None else raw
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_ROLLOUTS:
        raise ConfigError(where, f"must be an integer in [1, {MAX_ROLLOUTS}], got {raw!r}")
    return v


def _reevaluation(raw: Any, where: str) -> Reevaluation:
    table = _table(raw, _REEVAL_KEYS, where)
    default = _rollouts(table.get("rollouts"), f"{where} rollouts", 1)
    points = table.get("points", ["best"])
    if not isinstance(points, list) or not points or any(p not in POINTS for p in points) or len(set(points)) != len(points):
        raise ConfigError(f"{where} points", f"must be a list of distinct points, got {points!r}", POINTS)
    conditions: list[Condition] = []
    labels: set[str] = set()
    for i, c in enumerate(_tables(table.get("conditions", []), f"{where} conditions")):
        w = f"{where} conditions[{i}]"
        _table(c, _CONDITION_KEYS, w)
        label = unique_label(c.get("label"), labels, f"{w} label", "condition")
        options = c.get("oracle_options", {})
        if not isinstance(options, dict):
            raise ConfigError(f"{w} oracle_options", "must be a table of oracle options")
        jitter = c.get("jitter", 0.0)
        if isinstance(jitter, bool) or not isinstance(jitter, (int, float)) or not (math.isfinite(jitter) and 0 <= jitter < 1):
            raise ConfigError(f"{w} jitter", f"must be a fraction of each parameter's range in [0, 1), got {jitter!r}")
        description = c.get("description", "")
        if not isinstance(description, str):
            raise ConfigError(f"{w} description", f"must be a string, got {description!r}")
        conditions.append(Condition(label, dict(options), _rollouts(c.get("rollouts"), f"{w} rollouts", default),
                                    float(jitter), description))
    if not conditions:
        raise ConfigError(f"{where} conditions", "declare at least one condition ([[analysis.reevaluation.conditions]])")
    return Reevaluation(tuple(conditions), tuple(points))


def parse_reevaluation(raw: Any, where: str = "[analysis.reevaluation]") -> Reevaluation:
    """A re-evaluation table (``[analysis.reevaluation]``, see the module docstring), checked as in a
    campaign file: what ``devlearn reevaluate --conditions-from FILE`` reads from any file."""
    return _reevaluation(raw, where)


def parse_analysis(raw: Any, campaign: Campaign, where: str = "[analysis]",
                   known_cases: tuple[str, ...] = (), other_oracle: bool = False) -> Analysis:
    """The declared analysis of a resolved campaign (see the module docstring). Labels are checked
    against the grid's axes (cases against the chosen profile's and ``known_cases``, the file's own
    grid); a measure reading a re-evaluation condition needs that condition declared.
    ``other_oracle``: the campaign runs another oracle than the file's (a smoke profile's stand-in),
    so the conditions keep their labels and drop the oracle options written for the file's oracle,
    as the grid's variants do."""
    table = _table(raw, _ANALYSIS_KEYS, where)
    labels = _axes(campaign)
    known = {ax: set(ls) | (set(known_cases) if ax == "case" else set()) for ax, ls in labels.items() if ls}
    reeval = _reevaluation(table["reevaluation"], f"{where} reevaluation") if "reevaluation" in table else None
    if reeval is not None and other_oracle:
        reeval = Reevaluation(tuple(dataclasses.replace(c, oracle_options={}) for c in reeval.conditions), reeval.points)
    conditions = {c.label for c in reeval.conditions} if reeval is not None else set()

    def measures(raw_metrics: Any, w: str) -> tuple[Measure, ...]:
        ms = [raw_metrics] if isinstance(raw_metrics, str) else raw_metrics
        if not isinstance(ms, list) or not ms:
            raise ConfigError(w, f"must be a measure name or a non-empty list of them, got {raw_metrics!r}")
        out = tuple(parse_measure(m, w) for m in ms)
        for m in out:
            if m.condition is not None and m.condition not in conditions:
                raise ConfigError(w, f"{m.name!r} reads re-evaluation condition {m.condition!r}, which "
                                  "[analysis.reevaluation] does not declare", sorted(conditions) or ("no condition",))
        if len({m.name for m in out}) != len(out):
            raise ConfigError(w, f"a measure is listed twice in {ms!r}")
        return out

    comparisons: list[Comparison] = []
    names: set[str] = set()
    for i, c in enumerate(_tables(table.get("comparisons", []), f"{where} comparisons")):
        w = f"{where} comparisons[{i}]"
        _table(c, _COMPARISON_KEYS, w)
        name = unique_label(c.get("name"), names, f"{w} name", "comparison")
        family = _label(c.get("family", name), f"{w} family")
        metrics = measures(c.get("metrics"), f"{w} metrics")
        pairwise = c.get("pairwise")
        if pairwise is not None:
            if "a" in c or "b" in c:
                raise ConfigError(w, "give either pairwise or a and b, not both")
            if pairwise not in known:
                raise ConfigError(f"{w} pairwise", f"unknown axis {pairwise!r}", tuple(known))
            a = b = {}
        else:
            if "a" not in c or "b" not in c:
                raise ConfigError(w, "needs a and b (cell selectors) or pairwise (an axis)")
            a, b = _selector(c["a"], known, f"{w} a"), _selector(c["b"], known, f"{w} b")
            if set(a) != set(b):
                raise ConfigError(w, f"a and b must name the same axes, got {sorted(a)} and {sorted(b)}")
            if a == b:
                raise ConfigError(w, f"a and b select the same cells ({a})")
        only = _only(c.get("only", {}), known, f"{w} only")
        description = c.get("description", "")
        if not isinstance(description, str):
            raise ConfigError(f"{w} description", f"must be a string, got {description!r}")
        family_by = c.get("family_by", [])
        compared = set(a) | ({pairwise} if pairwise else set())
        if not isinstance(family_by, list) or any(ax not in known or ax in compared for ax in family_by):
            raise ConfigError(f"{w} family_by", f"must be a list of axes the comparison does not compare, got {family_by!r}",
                              tuple(ax for ax in known if ax not in compared))
        comparisons.append(Comparison(name, family, metrics, a, b, pairwise, only, _margin(c.get("margin"), f"{w} margin"),
                                      description, tuple(family_by)))
    friedman = []
    for i, f in enumerate(_tables(table.get("friedman", []), f"{where} friedman")):
        w = f"{where} friedman[{i}]"
        _table(f, _FRIEDMAN_KEYS, w)
        treatments = f.get("treatments")
        if treatments not in known:
            raise ConfigError(f"{w} treatments", f"unknown axis {treatments!r}", tuple(known))
        metric = measures(f.get("metric"), f"{w} metric")
        if len(metric) != 1:
            raise ConfigError(f"{w} metric", "must be one measure")
        name = _label(f.get("name", f"{treatments}-{i}"), f"{w} name")
        friedman.append(FriedmanTest(name, metric[0], treatments, _only(f.get("only", {}), known, f"{w} only")))
    return Analysis(tuple(comparisons), tuple(friedman), reeval, _probability(table.get("alpha"), f"{where} alpha", 0.05),
                    _probability(table.get("power"), f"{where} power", 0.8))


def _recorded_margin(raw: Any) -> float | None:
    """A recorded margin: a half-width, or the interval [0.5 - m, 0.5 + m] records of 0deac78 wrote."""
    if raw is None:
        return None
    return float(raw[1] - raw[0]) / 2 if isinstance(raw, list) else float(raw)


def analysis_from_record(record: dict) -> Analysis | None:
    """The analysis a campaign record (``campaign.json``) declares, parsed as when it was declared,
    or None when it declares none."""
    raw = record.get("analysis")
    if raw is None:
        return None
    def sel(raw: dict) -> dict[str, str | tuple[str, ...]]:
        return {k: v if isinstance(v, str) else tuple(v) for k, v in raw.items()}

    comps = [Comparison(c["name"], c["family"], tuple(parse_measure(m) for m in c["metrics"]), sel(c.get("a", {})),
                        sel(c.get("b", {})), c.get("pairwise"), {k: tuple(v) for k, v in c.get("only", {}).items()},
                        _recorded_margin(c.get("margin")), c.get("description", ""),
                        tuple(c.get("family_by", ())))
             for c in raw.get("comparisons", [])]
    fried = [FriedmanTest(f["name"], parse_measure(f["metric"]), f["treatments"],
                          {k: tuple(v) for k, v in f.get("only", {}).items()}) for f in raw.get("friedman", [])]
    re_raw = raw.get("reevaluation")
    reeval = None if re_raw is None else Reevaluation(
        tuple(Condition(c["label"], dict(c.get("oracle_options", {})), int(c["rollouts"]), float(c["jitter"]),
                        c.get("description", "")) for c in re_raw["conditions"]), tuple(re_raw["points"]))
    return Analysis(tuple(comps), tuple(fried), reeval, float(raw.get("alpha", 0.05)), float(raw.get("power", 0.8)))


__all__ = ["Analysis", "Comparison", "Condition", "FriedmanTest", "POINTS", "Reevaluation", "analysis_from_record",
           "parse_analysis", "parse_reevaluation"]
