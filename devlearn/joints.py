"""The joint table: which joints are actuated, their release groups, neutral angles and ranges.

A robot's joint table is *data kept next to its model* (``models/<robot>/joints.toml``), not Python
code, so a study can bring its own robot without touching devlearn. The file format::

    [model]
    name = "acroban"
    mjcf = "acroban.xml"            # optional; path relative to this file

    [[joint]]
    name = "pelvis_pitch"           # joint name (in the MJCF model, for MuJoCo oracles)
    group = 1                       # 1-based release group, trunk to tip (paper IV-A2)
    neutral = 0.0                   # rad; the angle of a frozen joint (motor space 0)
    range = [-0.35, 0.35]           # rad; the full angular range (motor space 1)

    [primitive]                     # optional; default the paper's CPG
    name = "dmp"                    # a name of devlearn.registry.primitives
    n_basis = 5                     # the primitive's options

Rows are in actuation order; a left/right pair of leg joints shares one group. Each row is checked
like a campaign file: an unknown key, a value of the wrong type or a non-integer group is one line
naming the file, the row and the key.

Every section belongs to an owner that checks it when the table is read, whichever oracle reads it:
``[[joint]]`` and ``[model]`` to the table, ``[primitive]`` to the primitive it names (``[cpg]``,
the older home of the Bézier CPG's ``period_range``, to that primitive too: :func:`primitive_spec`),
``[task]`` to the task it names, and each other section to the registered attachment of that name
(``[trolley]``; a plugin's attachment owns its own). A section no owner claims (``[trolly]``,
``[primitve]``) is one line listing the sections accepted: a misspelt section would otherwise be
dropped silently, and the run would go on without it.
"""

from __future__ import annotations

import math
import tomllib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, DevlearnError


@dataclass(frozen=True)
class JointSpec:
    """One actuated joint: name, release group, neutral angle and angular range (rad)."""

    name: str
    group: int
    neutral: float
    low: float
    high: float

    def __post_init__(self) -> None:
        if self.group < 1:
            raise ConfigError(f"joint {self.name!r} group", f"must be >= 1, got {self.group}")
        if not (self.low <= self.neutral <= self.high) or self.low == self.high:
            raise ConfigError(
                f"joint {self.name!r} range",
                f"needs low < high and low <= neutral <= high, got [{self.low}, {self.high}] neutral {self.neutral}",
            )


@dataclass(frozen=True)
class JointTable:
    """The ordered actuated joints of a robot, with vectorised views used by the motor space."""

    joints: tuple[JointSpec, ...]
    name: str = "robot"
    source: Path | None = None
    mjcf: Path | None = None
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if not self.joints:
            raise ConfigError("joint table", "has no joints")
        names = [j.name for j in self.joints]
        dup = sorted(n for n, count in Counter(names).items() if count > 1)  # linear: tables of 30,000 joints
        if dup:
            raise ConfigError("joint table", f"duplicate joint names {dup}")
        groups = sorted({j.group for j in self.joints})
        if groups != list(range(1, len(groups) + 1)):
            raise ConfigError("joint table groups", f"must be 1..G without gaps, got {groups}")

    def __len__(self) -> int:
        return len(self.joints)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def groups(self) -> np.ndarray:
        return np.array([j.group for j in self.joints], dtype=float)

    @property
    def neutral(self) -> np.ndarray:
        return np.array([j.neutral for j in self.joints], dtype=float)

    @property
    def low(self) -> np.ndarray:
        return np.array([j.low for j in self.joints], dtype=float)

    @property
    def high(self) -> np.ndarray:
        return np.array([j.high for j in self.joints], dtype=float)

    @property
    def primitive_spec(self) -> tuple[str, dict[str, Any]]:
        """The ``[primitive]`` table's name (default ``bezier-cpg``) and options (checked on load)."""
        return primitive_spec(self.extra)

    @property
    def n_groups(self) -> int:
        return int(max(j.group for j in self.joints))

    @classmethod
    def from_toml(cls, path: str | Path) -> "JointTable":
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError("joint table", f"file not found: {path}") from None
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError("joint table", f"{path} is not valid TOML: {exc}") from None
        except (UnicodeDecodeError, IsADirectoryError, PermissionError) as exc:
            raise ConfigError("joint table", f"{path} cannot be read as a TOML file ({type(exc).__name__})") from None
        accepted = table_sections()
        unknown = [k for k in data if k not in accepted]
        if unknown:
            raise ConfigError(f"joint table {path}", f"unknown section [{unknown[0]}]",
                              ", ".join(f"[{k}]" for k in sorted(accepted)))
        rows = data.get("joint")
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise ConfigError("joint table", f"{path} has no [[joint]] rows")
        joints = [_joint_row(row, f"{path} joint #{k + 1}") for k, row in enumerate(rows)]
        model = data.get("model", {})
        if not isinstance(model, dict):
            raise ConfigError(f"{path} model", "must be a table ([model])")
        unknown = sorted(set(model) - set(MODEL_KEYS))
        if unknown:
            raise ConfigError(f"{path} [model]", f"unknown keys {unknown}", sorted(MODEL_KEYS))
        mjcf = model.get("mjcf")
        if mjcf is not None and (not isinstance(mjcf, str) or not mjcf):
            raise ConfigError(f"{path} [model] mjcf", f"must be a file name (a string), got {mjcf!r}")
        _primitive_section(data, f"{path} [primitive]")
        _task_section(data.get("task", {}), f"{path} [task]")
        _attachment_sections(data, str(path))
        return cls(
            tuple(joints),
            name=str(model.get("name", path.parent.name)),
            source=path,
            mjcf=(path.parent / mjcf) if mjcf else None,
            extra={k: v for k, v in data.items() if k not in ("joint",)},
        )


JOINT_KEYS = ("name", "group", "neutral", "range")
MODEL_KEYS = ("name", "mjcf", "root", "torso_site", "head_site", "keyframe")  # the [model] section's keys
TABLE_SECTIONS = ("joint", "model")  # the sections the table itself owns


def table_sections() -> set[str]:
    """The sections a joint table accepts: the table's own, ``[primitive]`` (and ``[cpg]``, the CPG's),
    ``[task]`` (their registries' entries check them), and one per registered attachment (plugins
    included)."""
    from .registry import attachments

    return {*TABLE_SECTIONS, "primitive", LEGACY_CPG, "task", *attachments.names()}


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(where, f"must be a finite number, got {value!r}")
    return float(value)


def _joint_row(row: dict, where: str) -> JointSpec:
    """One ``[[joint]]`` row, every key checked (a typo would otherwise be dropped silently)."""
    unknown = sorted(set(row) - set(JOINT_KEYS))
    if unknown:
        raise ConfigError(where, f"unknown keys {unknown}", JOINT_KEYS)
    missing = [k for k in JOINT_KEYS if k not in row]
    if missing:
        raise ConfigError(where, f"missing keys {missing}", JOINT_KEYS)
    name = row["name"]
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where} name", f"must be a non-empty string, got {name!r}")
    group = row["group"]
    if isinstance(group, bool) or not isinstance(group, int):  # 2.9 is not silently group 2
        raise ConfigError(f"{where} ({name}) group", f"must be an integer >= 1, got {group!r}")
    rng = row["range"]
    if not isinstance(rng, list) or len(rng) != 2:
        raise ConfigError(f"{where} ({name}) range", f"must be a list of two numbers [low, high], got {rng!r}")
    low, high = (_number(v, f"{where} ({name}) range") for v in rng)
    return JointSpec(name, group, _number(row["neutral"], f"{where} ({name}) neutral"), low, high)


DEFAULT_PRIMITIVE = "bezier-cpg"  # the paper's CPG: a table without [primitive]
LEGACY_CPG = "cpg"  # the section that held the CPG's period_range before primitives owned their options


def primitive_spec(sections: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The primitive a table's sections name and the options they give it: ``[primitive]`` (``name``,
    default ``bezier-cpg``), with ``[cpg]``'s keys for the Bézier CPG, where tables written before
    the primitive owned its options keep its ``period_range``."""
    section = dict(sections.get("primitive", {}))
    name = section.pop("name", DEFAULT_PRIMITIVE)
    legacy = sections.get(LEGACY_CPG, {})
    if name == DEFAULT_PRIMITIVE and isinstance(legacy, dict):
        section = {**legacy, **section}
    return name, section


def _primitive_section(data: dict, where: str) -> None:
    """The ``[primitive]`` table names a registered primitive and only its options: a wrong name or
    key is one line listing the valid ones, at load time rather than at the first rollout. ``[cpg]``
    holds only the Bézier CPG's ``period_range``, and only for that primitive."""
    from .options import build_options
    from .registry import primitives

    section = data.get("primitive", {})
    if not isinstance(section, dict):
        raise ConfigError(where, "must be a table ([primitive])")
    legacy = data.get(LEGACY_CPG, {})
    cpg_where = where.replace("[primitive]", f"[{LEGACY_CPG}]")
    if not isinstance(legacy, dict):
        raise ConfigError(cpg_where, "must be a table ([cpg])")
    unknown = sorted(set(legacy) - {"period_range"})
    if unknown:
        raise ConfigError(cpg_where, f"unknown keys {unknown}", ["period_range"])
    name = section.get("name", DEFAULT_PRIMITIVE)
    if not isinstance(name, str):
        raise ConfigError(f"{where} name", f"must be a primitive's name (a string), got {name!r}")
    if name not in primitives:
        raise ConfigError(f"{where} name", f"unknown primitive {name!r}", primitives.names())
    if legacy and name != DEFAULT_PRIMITIVE:
        raise ConfigError(cpg_where, f"sets the {DEFAULT_PRIMITIVE} primitive's period_range, but the table's "
                          f"primitive is {name!r}", "no [cpg] section, or [primitive] options of that primitive")
    if legacy:  # its own keys first, so that a bad one is named where it is written
        build_options(primitives.get(name).Options, legacy, owner=f"{cpg_where} primitive {name!r}")
    _, options = primitive_spec(data)
    build_options(primitives.get(name).Options, options, owner=f"{where} primitive {name!r}")


def _task_section(section: object, where: str) -> None:
    """The ``[task]`` table names a registered task and only its options (as ``[primitive]``)."""
    from .options import build_options
    from .registry import tasks

    if not isinstance(section, dict):
        raise ConfigError(where, "must be a table ([task])", ['name = "walk-forward"'])
    options = dict(section)
    name = options.pop("name", None)
    if name is None:
        return  # the oracle that runs the table says which task it defaults to
    if not isinstance(name, str):
        raise ConfigError(f"{where} name", f"must be a task's name (a string), got {name!r}")
    try:
        task = tasks.get(name)
    except ConfigError as exc:
        raise ConfigError(f"{where} name", exc.problem, exc.accepted) from None
    build_options(task.Options, options, owner=where)


def _attachment_sections(data: dict, source: str) -> None:
    """Each attachment's section, checked by its attachment (its keys). The attachments are found in
    the registry, not through :mod:`devlearn.attachments`, whose contract imports the oracles' hooks
    and so, through them, this module: the table would sit in an import circle."""
    from .registry import attachments

    owned = (*TABLE_SECTIONS, "primitive", LEGACY_CPG, "task")
    for k in data:
        if k not in owned and not isinstance(data[k], dict):
            raise ConfigError(f"{source} [{k}]", "must be a table")
    names = set(attachments.names())
    for k, v in data.items():
        if k not in owned and k in names:
            attachments.get(k)(v, source)


def models_dir() -> Path:
    """The directory holding devlearn's shipped models.

    In a source checkout that is the repository's top-level ``models/``; an installed devlearn
    carries the same files as the package ``devlearn.models`` (see ``pyproject.toml``).
    """
    source_tree = Path(__file__).resolve().parent.parent / "models"
    if (source_tree / "acroban" / "joints.toml").is_file():
        return source_tree
    from importlib.resources import files

    try:
        return Path(str(files("devlearn.models")))
    except ModuleNotFoundError:
        raise DevlearnError("devlearn's shipped models are missing: reinstall devlearn") from None


ACROBAN_TABLES = {"paper": "joints.toml", "eleven-groups": "joints-eleven-groups.toml",
                  "tip-first": "joints-tip-first.toml"}


def acroban_joints(release_order: str = "paper") -> JointTable:
    """The joint table of the shipped Acroban model: ``models/acroban/joints.toml``, or a named
    variant of its release order (:data:`ACROBAN_TABLES`)."""
    if release_order not in ACROBAN_TABLES:
        raise ConfigError("acroban release_order", f"unknown order {release_order!r}", sorted(ACROBAN_TABLES))
    return JointTable.from_toml(models_dir() / "acroban" / ACROBAN_TABLES[release_order])
