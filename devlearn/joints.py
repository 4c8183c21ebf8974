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

Rows are in actuation order; a left/right pair of leg joints shares one group.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path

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
    period_range: tuple[float, float] = (0.5, 2.0)  # s, of the CPG: ``[cpg] period_range`` in the TOML

    def __post_init__(self) -> None:
        if not self.joints:
            raise ConfigError("joint table", "has no joints")
        names = [j.name for j in self.joints]
        dup = sorted({n for n in names if names.count(n) > 1})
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
        rows = data.get("joint")
        if not isinstance(rows, list):
            raise ConfigError("joint table", f"{path} has no [[joint]] rows")
        joints = []
        for k, row in enumerate(rows):
            missing = {"name", "group", "neutral", "range"} - set(row)
            if missing:
                raise ConfigError(f"{path} joint #{k + 1}", f"missing keys {sorted(missing)}", "name, group, neutral, range")
            lo, hi = row["range"]
            joints.append(JointSpec(str(row["name"]), int(row["group"]), float(row["neutral"]), float(lo), float(hi)))
        model = data.get("model", {})
        mjcf = model.get("mjcf")
        lo, hi = data.get("cpg", {}).get("period_range", (0.5, 2.0))
        return cls(
            tuple(joints),
            name=str(model.get("name", path.parent.name)),
            source=path,
            mjcf=(path.parent / mjcf) if mjcf else None,
            extra={k: v for k, v in data.items() if k not in ("joint",)},
            period_range=(float(lo), float(hi)),
        )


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


def acroban_joints() -> JointTable:
    """The joint table of the shipped Acroban model (``models/acroban/joints.toml``)."""
    return JointTable.from_toml(models_dir() / "acroban" / "joints.toml")
