"""Maturational constraints: the motor space of each joint as a function of the clock psi.

Paper IV-A2:

    MotorSpaceJoint_i = (psi + (D - i) * tan(alpha)) * tan(beta)

with alpha in (0, pi/2) setting how fast new joints are released as psi grows, beta in (0, pi/2)
how fast each joint's space widens, D how many release groups are open at psi = 0, and i the
1-based release group (trunk to tip; a left/right pair of leg joints shares one group). The value
is clipped to [0, 1] and read as the *fraction* of the joint's angular range open for exploration.

D is a number of groups, so a case that should open every group whatever the robot counts it from
the robot's last group: ``D = G + 9`` for a table of G groups (written ``D=G+9`` in a custom case).
The paper's case2 and case3 (D = 17 on Acroban's 8 groups) are written so: 9 ranks past the last
group open it wholly in case 2 (9 tan(0.01) tan(1.49) = 1.1, "all motor space is available at
the beginning") and at 8 % in case 3, on any robot. Cases 1 and 4 open the first 2 and 6 groups,
which is a count from the trunk on any robot.

Choice (the paper does not say how a fraction maps to angles; option ``MotorSpace(mode=...)``):

``"scaled"`` (default)
    the open interval is ``[n - f*(n - lo), n + f*(hi - n)]`` for neutral ``n`` and range
    ``[lo, hi]``: it is centred on the neutral angle in the sense that it shrinks towards it, it is
    exactly ``{n}`` at f = 0 (frozen) and exactly the whole range at f = 1, also when the neutral
    angle is not mid-range (the knees).
``"symmetric"``
    an interval of width ``f*(hi - lo)`` centred on ``n``, clipped to the range: symmetric about
    the neutral, but a joint whose neutral is off-centre never reaches its whole range.

Only the 7 angular keypoints of each joint are gated; the period and the phase keep the fixed
ranges of the CPG's options, because the paper's constraint is on each joint's angular
range (its motor space), and timing is not an angle. Another primitive says which of its parameters
are angles and how the others follow the joint's interval (:mod:`devlearn.primitives`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from .box import Box, check_points
from .errors import ConfigError
from .joints import JointTable

if TYPE_CHECKING:
    from .coordinates import CoordinateLayout
    from .primitives.base import Primitive


def motor_space_fraction(psi: float, alpha: float, beta: float, D: float, index) -> np.ndarray:
    """MotorSpaceJoint_i = (psi + (D - i)·tan(alpha))·tan(beta), clipped to [0, 1] (paper IV-A2).

    ``index`` is the 1-based release group (scalar or array); the result has its shape.
    """
    _check_case_parameters(alpha, beta, D, "motor_space_fraction")
    i = np.asarray(index, dtype=float)
    return np.clip((psi + (D - i) * math.tan(alpha)) * math.tan(beta), 0.0, 1.0)


def _check_case_parameters(alpha: float, beta: float, D: float, owner: str) -> None:
    for name, value in (("alpha", alpha), ("beta", beta)):
        if not (0.0 < value < math.pi / 2):
            raise ConfigError(f"{owner} {name}", f"must lie in (0, pi/2), got {value!r}", "0 < value < 1.5708")
    if not (D >= 0 and math.isfinite(D)):
        raise ConfigError(f"{owner} D", f"must be >= 0, got {D!r}", "D >= 0")


@dataclass(frozen=True)
class MaturationCase:
    """A maturational pathway (alpha, beta, D); ``gated=False`` opens the whole space from the start."""

    name: str
    alpha: float = 0.5
    beta: float = 0.17
    D: float = 2.0
    gated: bool = True
    description: str = ""
    D_after_last: bool = False  # D counts groups beyond the table's last one: D_eff = G + D

    def __post_init__(self) -> None:
        if self.gated:  # D = G + D may be checked only against a table (motor_space_fraction does)
            _check_case_parameters(self.alpha, self.beta, 0.0 if self.D_after_last else self.D, f"case {self.name!r}")
            if not math.isfinite(self.D):
                raise ConfigError(f"case {self.name!r} D", f"must be finite, got {self.D!r}")

    def depth(self, n_groups: int) -> float:
        """The D of the formula for a table of ``n_groups`` release groups."""
        return float(n_groups) + self.D if self.D_after_last else self.D

    def fraction(self, psi: float, groups) -> np.ndarray:
        g = np.asarray(groups, dtype=float)
        if not self.gated:
            return np.ones_like(g)
        return motor_space_fraction(psi, self.alpha, self.beta, self.depth(int(g.max())), g)


# The paper's four cases (section V-A) and the ungated baseline.
CASES: dict[str, MaturationCase] = {
    "case1": MaturationCase("case1", 0.5, 0.17, 2, description="strong constraints: 2 groups at ~10 %, slow growth"),
    "case2": MaturationCase("case2", 0.01, 1.49, 9, D_after_last=True,
                            description="no constraint: the whole space at once (D = G + 9)"),
    "case3": MaturationCase("case3", 0.05, 0.18, 9, D_after_last=True,
                            description="every joint released, small and slowly growing ranges (D = G + 9)"),
    "case4": MaturationCase("case4", 0.4, 0.2, 6, description="compromise: like case1 but more groups open at start"),
    "none": MaturationCase("none", gated=False, description="ungated baseline: the whole motor space from the start"),
}


def get_case(case: str | MaturationCase) -> MaturationCase:
    """A named case, or a custom one written ``"alpha=0.3,beta=0.2,D=4"`` (or ``D=G+9``: nine
    groups beyond the table's last, see the module docstring)."""
    if isinstance(case, MaturationCase):
        return case
    if case in CASES:
        return CASES[case]
    if "=" in case:
        values: dict[str, float] = {}
        after_last = False
        for part in case.split(","):
            key, _, value = part.partition("=")
            key, value = key.strip(), value.strip()
            if key not in ("alpha", "beta", "D"):
                raise ConfigError("case", f"unknown parameter {key!r} in {case!r}", "alpha, beta, D")
            if key == "D" and value.startswith("G"):
                after_last, value = True, value[1:].replace(" ", "") or "0"
            try:
                values[key] = float(value)
            except ValueError:
                raise ConfigError(f"case {key}", f"expected a number, got {value!r}", "a number, or D=G+N") from None
        missing = {"alpha", "beta", "D"} - set(values)
        if missing:
            raise ConfigError("case", f"{case!r} lacks {sorted(missing)}", "alpha=A,beta=B,D=N")
        return MaturationCase(case, values["alpha"], values["beta"], values["D"], description="custom",
                              D_after_last=after_last)
    raise ConfigError("case", f"unknown case {case!r}", [*sorted(CASES), "alpha=A,beta=B,D=N"])


@dataclass(frozen=True)
class ParameterLayout:
    """The flat parameter vector of a primitive, joint-major: joint ``j`` owns ``P`` parameters
    (:mod:`devlearn.primitives`), and the primitive says which of them the joint's interval gates
    and which ranges the others keep (the CPG's period and phase ranges are its options).

    ``primitive`` None is the paper's Bézier CPG with its default options, found by name in
    :data:`devlearn.registry.primitives`: the layout never imports a primitive, so the motor space
    does not depend on any one of them.
    """

    joints: JointTable
    primitive: Primitive | None = None

    def __post_init__(self) -> None:
        if self.primitive is None:
            from .joints import DEFAULT_PRIMITIVE
            from .registry import primitives

            object.__setattr__(self, "primitive", primitives.get(DEFAULT_PRIMITIVE)(self.joints))
        elif self.primitive.joints != self.joints:
            raise ConfigError("parameter layout", "the primitive was built for another joint table")

    @property
    def motor_primitive(self) -> Primitive:
        """The primitive, resolved (the CPG when built with none)."""
        assert self.primitive is not None
        return self.primitive

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def params_per_joint(self) -> int:
        return self.motor_primitive.params_per_joint

    @property
    def dim(self) -> int:
        return self.params_per_joint * self.n_joints

    def reshape(self, x: np.ndarray) -> np.ndarray:
        """(..., dim) -> (..., J, P)."""
        return np.asarray(x, dtype=float).reshape(*np.shape(x)[:-1], self.n_joints, self.params_per_joint)

    def parameter_names(self) -> list[str]:
        own = self.motor_primitive.parameter_names
        return [f"{j}.{p}" for j in self.joints.names for p in own]

    def joint_of_parameter(self) -> np.ndarray:
        """(dim,) the 0-based joint of every parameter."""
        return np.repeat(np.arange(self.n_joints), self.params_per_joint)

    def neutral(self) -> np.ndarray:
        """A vector holding every joint at its neutral angle (the CPG: period 1 s, phase 0)."""
        return self.motor_primitive.neutral().reshape(-1)

    def box(self, lo_j: np.ndarray, hi_j: np.ndarray) -> Box:
        """The parameter box of per-joint angle intervals, mapped by the primitive (the CPG:
        keypoints gated, period and phase fixed)."""
        low, up = self.motor_primitive.joint_box(lo_j, hi_j)
        flat_low, flat_up = low.reshape(-1), up.reshape(-1)
        return Box(flat_low, flat_up, neutral=np.clip(self.neutral(), flat_low, flat_up))

    def targets(self, params: np.ndarray, times: np.ndarray) -> np.ndarray:
        """The primitive's joint angles: ``params`` (n, dim), ``times`` (S,) -> (n, S, J)."""
        return self.motor_primitive.targets(params, times)

    def validate(self, x: np.ndarray, field: str = "parameters") -> np.ndarray:
        """Check shape and finiteness of one vector (dim,) or a batch (n, dim); return float array."""
        return check_points(x, self.dim, field)


MODES = ("scaled", "symmetric")


def check_mode(mode: str) -> None:
    """A motor-space mode is one of :data:`MODES`."""
    if mode not in MODES:
        raise ConfigError("motor_space_mode", f"unknown mode {mode!r}", list(MODES))


@dataclass(frozen=True)
class MotorSpace:
    """Turns the maturational clock psi into the per-parameter box of a maturation case."""

    layout: "ParameterLayout | CoordinateLayout"
    case: MaturationCase
    mode: Literal["scaled", "symmetric"] = "scaled"

    def __post_init__(self) -> None:
        check_mode(self.mode)

    def fractions(self, psi: float) -> np.ndarray:
        """Per-joint fraction of the angular range open at ``psi``, shape (J,)."""
        return self.case.fraction(psi, self.layout.joints.groups)

    def released(self, psi: float) -> np.ndarray:
        """Mask of the joints that can move at ``psi`` (fraction > 0)."""
        return self.fractions(psi) > 0

    def joint_intervals(self, psi: float) -> tuple[np.ndarray, np.ndarray]:
        j = self.layout.joints
        f = self.fractions(psi)
        n, lo, hi = j.neutral, j.low, j.high
        if self.mode == "scaled":
            return n - f * (n - lo), n + f * (hi - n)
        half = 0.5 * f * (hi - lo)
        return np.maximum(n - half, lo), np.minimum(n + half, hi)

    def box(self, psi: float) -> Box:
        """The box [Gamma_low, Gamma_up] of every parameter at ``psi`` (the layout maps the joints'
        intervals onto its parameters), with the layout's neutral point."""
        return self.layout.box(*self.joint_intervals(psi))
