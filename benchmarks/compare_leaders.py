"""The follow-ups of ``compare_optimizers_linear.toml``, declared from its finished campaign by a rule
fixed before its results existed, so that the choice of the leaders cannot be tuned to the data.

**The rule** (fixed on 2026-12-22, while the campaign ran and before any of its results was read):
the *leaders* are the two optimizers other than the hill-climber with the lowest (best) Friedman
mean rank on the campaign's first declared Friedman test (``robust-distance``: the measure
``reeval:noise``, treatments = optimizer, blocks = case x seed), as ``devlearn report`` computes it
(:func:`devlearn.report.declared.friedman_results` on :func:`devlearn.report.declared.run_measures`,
that is :func:`devlearn.report.inference.friedman_cd`). Ties in mean rank are broken by the higher
median of ``reeval:noise`` over all the optimizer's runs (its better side: the measure's own), then
by the campaign's optimizer order. Why a rule written now: the follow-ups spend ten hours of the
machine on two optimizers, and picking them after a look at the tables would make their tests
read as confirmation of what was picked.

The source is refused, in one line with exit status 2, when it is not a ``compare_optimizers_linear``
campaign, when one of its runs is missing, unfinished or damaged, when its re-evaluation under the
declared conditions is missing for a run, when its first declared Friedman test is not the rule's,
and when it ran another profile than the file's own grid (the ``smoke`` profile: its leaders are
those of a stand-in oracle, and its record drops the noise options written for Acroban); that last
one is allowed by ``--any-profile``, to check the machinery in seconds (the tests do).

It writes two campaign files (each atomically; an existing file is refused unless ``--force``,
since a campaign file is a declaration):

* ``compare_leaders.toml`` -- question (3), the leaders at the paper's budget: hill-climber and the
  two leaders (the source's names, labels and options), cases ``case1``, ``case4`` and ``none``, 5
  seeds, 9,200 rollouts, the linear clock per rollout at the rate that brings psi at the budget's
  end where the source's brought it (4/9200: psi 4 at the 9,200th rollout, as 4/2000 at the
  2,000th); declared tests: each leader against the hill-climber per case and case 1 and case 4
  against ``none`` per optimizer on ``reeval:noise``, the same on ``fall_share`` and
  ``rollouts_to:0.1`` as secondary families, a Friedman test on ``reeval:noise``; the source's
  re-evaluation, copied from its ``campaign.json``. Does the ranking at 2,000 hold at 9,200?
* ``compare_noise.toml`` -- question (4), noise: the same three optimizers on case 1, 5 seeds, 2,000
  rollouts at the source's clock, with the source's re-evaluation condition ``noise`` on during
  learning (its oracle options as the grid's): an elitist hill-climber keeps a lucky rollout for
  good; do the rankings change when the luck is taken away? Declared: each leader against the
  hill-climber on ``reeval:noise`` and ``fall_share`` (one family of 4), a Friedman test on
  ``reeval:noise`` (the ranking under noise). The comparison with the source's noise-free case-1
  cells cannot be a test inside one campaign (another campaign, another directory, runs of another
  grid): reading the rank order at 2,000 noise-free against the rank order under noise is
  descriptive, and a page that reads them side by side says so.

Both keep the source's ``[execution]`` and its ``smoke`` profile (the synthetic oracle, restricted
to the three optimizers), so ``devlearn campaign FILE --profile smoke`` checks them in seconds.

    python benchmarks/compare_leaders.py out/cmp-lin                     # writes benchmarks/compare_*.toml
    python benchmarks/compare_leaders.py out/cmp-lin --reevaluation out/reeval/cmp-lin --out-dir DIR
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
import textwrap
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

if __package__ in (None, ""):  # run as a file (python benchmarks/X.py): the checkout on the path, as python -m gives
    sys.path[0] = str(Path(__file__).resolve().parents[1])

from devlearn.campaign.analysis import Analysis, Reevaluation, analysis_from_record  # noqa: E402
from devlearn.campaign.directory import CAMPAIGN_FILE, CampaignDirectory  # noqa: E402
from devlearn.campaign.naming import runs_line  # noqa: E402
from devlearn.campaign.reevaluations import OUT_DIR, check_declaration, load_reevaluation  # noqa: E402
from devlearn.campaign.spec import DEFAULT_PROFILE  # noqa: E402
from devlearn.errors import ConfigError, DamagedError  # noqa: E402
from devlearn.report.data import load_campaign_data  # noqa: E402
from devlearn.report.declared import axis_labels, friedman_results, run_measures  # noqa: E402
from devlearn.storage import atomic_write_bytes  # noqa: E402

SOURCE_NAME = "compare_optimizers_linear"
HILL_CLIMBER = "hill-climber"
FRIEDMAN = ("robust-distance", "reeval:noise", "optimizer")  # the rule's test: name, measure, treatments
N_LEADERS = 2
SEEDS = 5
LEADERS_CASES = ("case1", "case4", "none")
LEADERS_EVALUATIONS = 9200  # the paper's budget (300 iterations of the hill-climber)
NOISE_CASES = ("case1",)
NOISE_CONDITION = "noise"
SECONDARY = ("fall_share", "rollouts_to:0.1")
LEADERS_FILE, NOISE_FILE = "compare_leaders.toml", "compare_noise.toml"
BENCHMARKS = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Source:
    """A finished source campaign: its directory, record, the campaign file it ran (parsed from the
    record's ``source_text``), its declared analysis and its re-evaluation table."""

    path: Path
    record: dict[str, Any]
    file: dict[str, Any]
    analysis: Analysis
    reevaluation: pd.DataFrame

    @property
    def declared_reevaluation(self) -> Reevaluation:
        assert self.analysis.reevaluation is not None  # read_source refuses a source without one
        return self.analysis.reevaluation

    @property
    def commit(self) -> str:
        prov = self.record.get("provenance") or {}
        return str(prov.get("git_commit") or "an unrecorded commit")

    @property
    def optimizer_order(self) -> list[str]:
        return list(self.record.get("order", {}).get("optimizers", list(self.record["grid"]["optimizers"])))


@dataclass(frozen=True)
class Leaders:
    """What the rule chose: the leaders, best first, and what it read to choose them."""

    labels: tuple[str, ...]
    mean_ranks: pd.Series  # every optimizer's mean rank, best first (friedman_cd's order)
    medians: dict[str, float]  # every optimizer's median reeval:noise over its runs
    n_blocks: int
    p: float


def read_source(path: Path, reevaluation_dir: Path | None = None, *, any_profile: bool = False) -> Source:
    """The finished campaign at ``path`` and its re-evaluation (``reevaluation_dir``, default
    ``path/reevaluation``), or one :class:`ConfigError` saying why it cannot be the rule's source
    (module docstring)."""
    if not (path / CAMPAIGN_FILE).is_file():
        raise ConfigError("CAMPAIGN_DIR", f"{path} holds no {CAMPAIGN_FILE}", f"a finished {SOURCE_NAME} campaign directory")
    cd = CampaignDirectory(path)
    record = cd.record()
    if record.get("name") != SOURCE_NAME:
        raise ConfigError("CAMPAIGN_DIR", f"{path} is campaign {record.get('name')!r}, not {SOURCE_NAME!r}",
                      f"a directory written by devlearn campaign benchmarks/{SOURCE_NAME}.toml")
    if record.get("profile") != DEFAULT_PROFILE and not any_profile:
        raise ConfigError("CAMPAIGN_DIR", f"{path} ran profile {record.get('profile')!r}, not the file's own grid "
                      f"({DEFAULT_PROFILE!r}): its leaders are not the campaign's",
                      "the full campaign's directory, or --any-profile to check the machinery")
    runs = record.get("runs")
    if not isinstance(runs, list) or not runs:
        raise DamagedError(path / CAMPAIGN_FILE, "has no list of the grid's runs", "restore it from a backup")
    check = cd.verify(runs)
    if check.bad:
        raise ConfigError("CAMPAIGN_DIR", f"{path} is not finished: {len(check.bad)} of {len(runs)} runs are missing, "
                      f"unfinished or damaged: {runs_line(check.bad)}",
                      "finish it (rerun the same devlearn campaign command), then run this again")
    analysis = analysis_from_record(record)
    if analysis is None or analysis.reevaluation is None or not analysis.friedman:
        raise ConfigError("CAMPAIGN_DIR", f"{path} declares no Friedman test or no re-evaluation",
                      f"a {SOURCE_NAME} campaign as its file declares it")
    first = analysis.friedman[0]
    if (first.name, first.metric.name, first.treatments) != FRIEDMAN or first.only:
        raise ConfigError("CAMPAIGN_DIR", f"{path}'s first declared Friedman test is {first.name!r} on "
                      f"{first.metric.name} over {first.treatments}, not the rule's {FRIEDMAN[0]!r} on "
                      f"{FRIEDMAN[1]} over {FRIEDMAN[2]}")
    where = reevaluation_dir if reevaluation_dir is not None else path / OUT_DIR
    if where.is_dir():
        check_declaration(sorted(where.glob("*.json")), analysis.reevaluation, where)
    table = load_reevaluation(path, reevaluation_dir)
    condition = first.metric.condition
    have = set() if table.empty else set(table.loc[table["condition"] == condition, "run_id"].astype(str))
    lacking = [r for r in runs if r not in have]
    if lacking:
        raise ConfigError("--reevaluation", f"the re-evaluation under {condition!r} is missing in {where} for "
                      f"{len(lacking)} of {len(runs)} runs ({', '.join(lacking[:3])}{' ...' if len(lacking) > 3 else ''})",
                      f"devlearn reevaluate {path}" + (f" --out {where}" if reevaluation_dir is not None else ""))
    text = record.get("source_text")
    if not isinstance(text, str):
        raise DamagedError(path / CAMPAIGN_FILE, "keeps no source_text (the campaign file it ran)",
                           "restore it from a backup")
    return Source(path, record, tomllib.loads(text), analysis, table)


def choose_leaders(source: Source) -> Leaders:
    """The rule (module docstring), on the report's own Friedman test of the source."""
    data = load_campaign_data(source.path)
    first = source.analysis.friedman[0]
    frame = run_measures(data, [first.metric], source.reevaluation)
    labels = axis_labels(data)
    only = dataclasses.replace(source.analysis, friedman=(first,))
    [(_, _, result, why)] = friedman_results(only, frame, labels, source.analysis.alpha)
    if result is None:
        raise ConfigError("CAMPAIGN_DIR", f"{source.path}: the Friedman test {first.name!r} could not run: {why}")
    medians: dict[str, float] = {}
    for label in result.mean_ranks.index:
        v = frame.loc[frame["optimizer"] == label, first.metric.name].to_numpy(dtype=float)
        v = v[~np.isnan(v)]
        medians[str(label)] = float(np.median(v)) if len(v) else math.nan
    labels_ranked = rank_leaders(result.mean_ranks, result.n_blocks, medians, source.optimizer_order,
                                 higher_is_better=first.metric.better == "higher")
    if HILL_CLIMBER not in result.mean_ranks.index or len(labels_ranked) < N_LEADERS:
        raise ConfigError("CAMPAIGN_DIR", f"{source.path}: the Friedman test ranks {', '.join(result.mean_ranks.index)}: "
                      f"it needs the {HILL_CLIMBER} and {N_LEADERS} others")
    return Leaders(tuple(labels_ranked[:N_LEADERS]), result.mean_ranks, medians, result.n_blocks, result.p)


def rank_leaders(mean_ranks: pd.Series, n_blocks: int, medians: Mapping[str, float], order: Sequence[str], *,
                 higher_is_better: bool = True) -> list[str]:
    """Every optimizer but the hill-climber, best first by the rule: the lowest mean rank, then the
    better median of the measure (a NaN median last), then the campaign's optimizer order. Mean
    ranks are compared as rank sums (midranks make them multiples of 1/2), so a tie is exact and
    not a matter of float rounding."""
    sign = -1.0 if higher_is_better else 1.0

    def key(label: str) -> tuple[int, float, int]:
        rank_sum = round(2 * float(mean_ranks[label]) * n_blocks)
        med = medians.get(label, math.nan)
        return (rank_sum, math.inf if math.isnan(med) else sign * med,
                list(order).index(label) if label in order else len(order))

    return sorted((str(x) for x in mean_ranks.index if x != HILL_CLIMBER), key=key)


# -- the TOML a declaration is written in -----------------------------------------------------------------


def toml_value(v: Any) -> str:
    """``v`` as a TOML value: strings, booleans, integers, floats (Python's shortest repr, which TOML
    reads back to the same float), arrays and inline tables."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }" if v else "{}"
    raise TypeError(f"no TOML form for {type(v).__name__}")


def toml_key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "_-" for c in k) else toml_value(k)


def _table(header: str, items: Mapping[str, Any]) -> list[str]:
    return [header, *(f"{toml_key(k)} = {toml_value(v)}" for k, v in items.items()), ""]


def _comment(text: str, width: int = 100) -> list[str]:
    """``text`` as comment lines: each paragraph (blank-line separated) refilled to ``width``, except
    the lines of a paragraph that starts with two spaces (commands), kept as they are."""
    out: list[str] = []
    for para in text.split("\n\n"):
        if out:
            out.append("#")
        if para.startswith("  "):
            out += [f"# {line}".rstrip() for line in para.splitlines()]
        else:
            out += [f"# {line}" for line in textwrap.wrap(" ".join(para.split()), width - 2, break_on_hyphens=False,
                                                              break_long_words=False)]
    return out


def _source_optimizers(source: Source, labels: Sequence[str]) -> list[dict[str, Any]]:
    """The source file's ``[[grid.optimizers]]`` entries of ``labels``, as written (name, label, options)."""
    by_label = {}
    for item in source.file["grid"]["optimizers"]:
        label = item.get("label", re.sub(r"[^A-Za-z0-9._-]", "-", item["name"]))  # spec.py's default label
        by_label[str(label)] = item
    for label in labels:
        if label not in by_label:
            raise ConfigError("CAMPAIGN_DIR", f"{source.path}: its campaign file lists no optimizer labelled {label!r}")
    return [by_label[label] for label in labels]


def _schedule(source: Source) -> dict[str, Any]:
    [schedule] = source.file["grid"]["schedules"]
    return schedule


def _smoke(source: Source, labels: Sequence[str]) -> dict[str, Any]:
    """The source's smoke profile, its optimizer options restricted to ``labels``."""
    smoke = dict(source.file.get("profiles", {}).get("smoke", {}))
    if "optimizer_options" in smoke:
        smoke["optimizer_options"] = {k: v for k, v in smoke["optimizer_options"].items() if k in labels}
    return smoke


def _reevaluation_lines(reeval: Reevaluation) -> list[str]:
    """The source's declared re-evaluation, condition by condition as its campaign.json records it."""
    out = _table("[analysis.reevaluation]", {"points": list(reeval.points)})
    for c in reeval.conditions:
        out += _table("[[analysis.reevaluation.conditions]]", {
            "label": c.label, **({"description": c.description} if c.description else {}),
            **({"oracle_options": c.oracle_options} if c.oracle_options else {}),
            **({"jitter": c.jitter} if c.jitter else {}), "rollouts": c.rollouts})
    return out


def _grid_lines(source: Source, labels: Sequence[str], cases: Sequence[str], evaluations: int,
                schedule_options: dict[str, Any], oracle_options: dict[str, Any] | None = None) -> list[str]:
    grid = source.file["grid"]
    out = _table("[grid]", {"oracle": grid["oracle"], **({"oracle_options": oracle_options} if oracle_options else {}),
                            "cases": list(cases), "seeds": SEEDS, "evaluations": evaluations,
                            **({"fall_penalty": grid["fall_penalty"]} if "fall_penalty" in grid else {})})
    for item in _source_optimizers(source, labels):
        out += _table("[[grid.optimizers]]", item)
    out += _table("[[grid.schedules]]", {"name": _schedule(source)["name"], "options": schedule_options})
    return out


def _comparison(name: str, family: str, metrics: Sequence[str], a: dict, b: dict, family_by: Sequence[str] = (),
                description: str = "") -> list[str]:
    return _table("[[analysis.comparisons]]", {
        "name": name, "family": family, **({"family_by": list(family_by)} if family_by else {}),
        **({"description": description} if description else {}), "metrics": list(metrics), "a": a, "b": b})


def _tail(source: Source, labels: Sequence[str]) -> list[str]:
    return [*_table("[execution]", source.file.get("execution", {})),
            "# seconds: the machinery on the synthetic oracle, the source's smoke profile; says nothing about learning",
            *_table("[profiles.smoke]", _smoke(source, labels))]


def _ranks_text(leaders: Leaders) -> str:
    return ", ".join(f"{k} {v:.2f}" for k, v in leaders.mean_ranks.items())


def _provenance_text(source: Source, leaders: Leaders) -> str:
    first = source.analysis.friedman[0]
    return (f"\n\nWritten by benchmarks/compare_leaders.py from the finished campaign {source.path} ({SOURCE_NAME},\n"
            f"profile {source.record.get('profile')}, {len(source.record['runs'])} runs, devlearn commit {source.commit}).\n"
            f"The rule, fixed on 2026-12-22 before any of that campaign's results was read: the leaders are the\n"
            f"two optimizers other than the {HILL_CLIMBER} with the lowest mean rank on its first declared\n"
            f"Friedman test ({first.name}: {first.metric.name}, blocks = case x seed); ties by the median of\n"
            f"{first.metric.name} over all its runs, then the campaign's optimizer order.\n"
            f"Mean ranks (1 = best) over {leaders.n_blocks} blocks, Friedman p {leaders.p:.3g}: "
            f"{_ranks_text(leaders)}.\n"
            f"Leaders: {', '.join(leaders.labels)}.\n\n")


def _cost(source: Source, rollouts: int) -> str:
    """The rollouts a grid spends beside the source's: its cost in the source's units (a rollout of
    the same oracle costs about the same whatever the optimizer)."""
    theirs = len(source.record["runs"]) * int(source.record["grid"].get("evaluations") or 0)
    return f"{rollouts:,} rollouts" + (f", {rollouts / theirs:.2f} times the source's {theirs:,}" if theirs else "")


def _optimizer_sides(leaders: Leaders) -> tuple[dict, dict]:
    return {"optimizer": list(leaders.labels)}, {"optimizer": HILL_CLIMBER}


def leaders_toml(source: Source, leaders: Leaders) -> str:
    """``compare_leaders.toml``: question (3), the leaders at the paper's budget (module docstring)."""
    schedule = _schedule(source)
    rate0, n0 = float(schedule["options"]["rate"]), int(source.file["grid"]["evaluations"])
    psi_end = rate0 * n0
    rate = psi_end / LEADERS_EVALUATIONS
    labels = [HILL_CLIMBER, *leaders.labels]
    n_runs = len(labels) * len(LEADERS_CASES) * SEEDS
    head = (f"The leaders at the paper's budget, follow-up (3) of {SOURCE_NAME}.toml: does its ranking at\n"
            f"{n0:,} rollouts hold at {LEADERS_EVALUATIONS:,}? The {HILL_CLIMBER} and the two leaders, with the source's\n"
            f"names, labels and options, on {', '.join(LEADERS_CASES)}, {SEEDS} seeds, "
            f"{LEADERS_EVALUATIONS:,} rollouts per run.\n"
            f"{_provenance_text(source, leaders)}"
            f"The clock: linear per rollout. The source ran rate {rate0:g} x {n0:,} rollouts = psi {psi_end:g} at its\n"
            f"budget's end; here rate = {psi_end:g} / {LEADERS_EVALUATIONS:,} = {rate!r}, so psi = rate x rollouts\n"
            f"reaches {psi_end:g} at the {LEADERS_EVALUATIONS:,}th rollout, as it did at the {n0:,}th there.\n\n"
            f"The tests are declared before the first run. With {SEEDS} seeds a side the exact Mann-Whitney's\n"
            f"smallest p is 0.0079: each family below holds 2 (primary) or 4 (secondary) tests, so Holm can pass.\n"
            f"Primary, on reeval:noise: each leader against the {HILL_CLIMBER}, one family per case; case1 and\n"
            f"case4 against none, one family per optimizer. Secondary: the same on {' and '.join(SECONDARY)}.\n"
            f"A Friedman test ranks the three on reeval:noise over the {len(LEADERS_CASES) * SEEDS} (case, seed) blocks.\n\n"
            f"  devlearn campaign benchmarks/{LEADERS_FILE} --profile smoke --out out/leaders-smoke   # seconds\n"
            f"  devlearn campaign benchmarks/{LEADERS_FILE} --out out/leaders --parallel-runs 2\n"
            f"  devlearn reevaluate out/leaders && devlearn report out/leaders\n\n"
            f"{n_runs} runs, {_cost(source, n_runs * LEADERS_EVALUATIONS)}.")
    a, b = _optimizer_sides(leaders)
    lines = [*_comment(head), "",
             *_table("[campaign]", {"name": "compare_leaders", "description":
                                    f"The two leaders of {SOURCE_NAME} and the {HILL_CLIMBER} on case1, case4 and "
                                    f"none at {LEADERS_EVALUATIONS:,} rollouts, linear clock per rollout, declared tests"}),
             *_grid_lines(source, labels, LEADERS_CASES, LEADERS_EVALUATIONS, {**schedule["options"], "rate": rate}),
             *_table("[analysis]", {"alpha": source.analysis.alpha, "power": source.analysis.power}),
             *_comparison("vs-hill-climber", "vs-hill-climber", ["reeval:noise"], a, b, ["case"],
                          f"each leader against the {HILL_CLIMBER}, within each case: the robust distance"),
             *_comparison("maturation-case1", "maturation", ["reeval:noise"], {"case": "case1"}, {"case": "none"},
                          ["optimizer"], "case 1 and case 4 against the ungated none, per optimizer: the robust distance"),
             *_comparison("maturation-case4", "maturation", ["reeval:noise"], {"case": "case4"}, {"case": "none"},
                          ["optimizer"]),
             *_comparison("vs-hill-climber-way", "vs-hill-climber-secondary", SECONDARY, a, b, ["case"],
                          f"the way there, each leader against the {HILL_CLIMBER} per case: falls, rollouts to 10 cm"),
             *_comparison("maturation-case1-way", "maturation-secondary", SECONDARY, {"case": "case1"},
                          {"case": "none"}, ["optimizer"], "the way there, case 1 and case 4 against none per optimizer"),
             *_comparison("maturation-case4-way", "maturation-secondary", SECONDARY, {"case": "case4"},
                          {"case": "none"}, ["optimizer"]),
             *_table("[[analysis.friedman]]", {"name": "robust-distance", "metric": "reeval:noise",
                                               "treatments": "optimizer"}),
             *_reevaluation_lines(source.declared_reevaluation),
             *_tail(source, labels)]
    return "\n".join(lines).rstrip() + "\n"


def noise_options(source: Source) -> dict[str, Any]:
    """The oracle options of the source's declared re-evaluation condition ``noise``."""
    for c in source.declared_reevaluation.conditions:
        if c.label == NOISE_CONDITION:
            return dict(c.oracle_options)
    raise ConfigError("CAMPAIGN_DIR", f"{source.path} declares no re-evaluation condition {NOISE_CONDITION!r}")


def noise_toml(source: Source, leaders: Leaders) -> str:
    """``compare_noise.toml``: question (4), the leaders under noise while learning (module docstring)."""
    schedule = _schedule(source)
    n0 = int(source.file["grid"]["evaluations"])
    labels = [HILL_CLIMBER, *leaders.labels]
    options = noise_options(source)
    head = (f"Noise, follow-up (4) of {SOURCE_NAME}.toml: an elitist hill-climber keeps a lucky rollout for\n"
            f"good; do the rankings change when the luck is taken away? The {HILL_CLIMBER} and the two leaders,\n"
            f"with the source's names, labels and options, on {', '.join(NOISE_CASES)}, {SEEDS} seeds, {n0:,} rollouts and the\n"
            f"source's clock (linear per rollout, rate {schedule['options']['rate']!r}), every learning rollout under the\n"
            f"source's re-evaluation condition {NOISE_CONDITION!r} (its oracle options as the grid's, keyed by the rollout).\n"
            f"{_provenance_text(source, leaders)}"
            f"Declared before the first run: each leader against the {HILL_CLIMBER} on reeval:noise and fall_share,\n"
            f"one family of 4 tests (5 seeds a side: Holm over 4 can pass); a Friedman test ranks the three on\n"
            f"reeval:noise over the {len(NOISE_CASES) * SEEDS} seeds. Against the source's noise-free case-1 cells no test is\n"
            f"possible inside one campaign: the rank order at {n0:,} noise-free against the rank order under noise is\n"
            f"a descriptive reading, and a page that reads them side by side says so.\n\n"
            f"  devlearn campaign benchmarks/{NOISE_FILE} --profile smoke --out out/noise-smoke   # seconds\n"
            f"  devlearn campaign benchmarks/{NOISE_FILE} --out out/noise --parallel-runs 2\n"
            f"  devlearn reevaluate out/noise && devlearn report out/noise\n\n"
            f"{len(labels) * len(NOISE_CASES) * SEEDS} runs, {_cost(source, len(labels) * len(NOISE_CASES) * SEEDS * n0)}.")
    a, b = _optimizer_sides(leaders)
    lines = [*_comment(head), "",
             *_table("[campaign]", {"name": "compare_noise", "description":
                                    f"The two leaders of {SOURCE_NAME} and the {HILL_CLIMBER} on case1 with noise while "
                                    f"learning, {n0:,} rollouts, linear clock per rollout, declared tests"}),
             *_grid_lines(source, labels, NOISE_CASES, n0, dict(schedule["options"]), options),
             *_table("[analysis]", {"alpha": source.analysis.alpha, "power": source.analysis.power}),
             *_comparison("vs-hill-climber", "vs-hill-climber", ["reeval:noise", "fall_share"], a, b, (),
                          f"each leader against the {HILL_CLIMBER} under noise while learning: the robust distance "
                          "and the falls"),
             *_table("[[analysis.friedman]]", {"name": "robust-distance", "metric": "reeval:noise",
                                               "treatments": "optimizer"}),
             *_reevaluation_lines(source.declared_reevaluation),
             *_tail(source, labels)]
    return "\n".join(lines).rstrip() + "\n"


def write_declarations(files: Mapping[Path, str], force: bool) -> None:
    """Write each file atomically; refuse, before writing any, a file that exists unless ``force``:
    a campaign file is a declaration, and overwriting one silently would rewrite what was declared."""
    there = [str(p) for p in files if p.exists()]
    if there and not force:
        raise ConfigError("--out-dir", f"{', '.join(there)} already exist(s): a campaign file is a declaration",
                      "--force to replace it, or another --out-dir")
    for path, text in files.items():
        atomic_write_bytes(path, text.encode())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("campaign", type=Path, metavar="CAMPAIGN_DIR", help=f"a finished {SOURCE_NAME} campaign directory")
    ap.add_argument("--reevaluation", type=Path, default=None, metavar="DIR",
                    help=f"where devlearn reevaluate wrote its tables (default CAMPAIGN_DIR/{OUT_DIR})")
    ap.add_argument("--out-dir", type=Path, default=BENCHMARKS, help="where to write the two files (default benchmarks/)")
    ap.add_argument("--force", action="store_true", help="replace existing files")
    ap.add_argument("--any-profile", action="store_true",
                    help="accept a source run on another profile (smoke): to check the machinery, not a declaration")
    args = ap.parse_args(argv)
    try:
        source = read_source(args.campaign, args.reevaluation, any_profile=args.any_profile)
        leaders = choose_leaders(source)
        write_declarations({args.out_dir / LEADERS_FILE: leaders_toml(source, leaders),
                            args.out_dir / NOISE_FILE: noise_toml(source, leaders)}, args.force)
    except ConfigError as exc:
        print(f"compare_leaders.py: error: {exc}", file=sys.stderr)
        return 2
    except DamagedError as exc:
        print(f"compare_leaders.py: error: {exc}", file=sys.stderr)
        return 1
    print(f"leaders: {', '.join(leaders.labels)} (mean ranks {_ranks_text(leaders)}); wrote "
          f"{args.out_dir / LEADERS_FILE} and {args.out_dir / NOISE_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
