"""The ``acroban`` oracle: the shipped Acroban model with its trolley (paper III, IV).

One configuration of :class:`~devlearn.oracles.mujoco_oracle.MujocoOracle`: the MJCF
``models/acroban/acroban.xml`` and its joint table ``models/acroban/joints.toml`` (17 actuated
joints in release order, 8 groups; passive arms holding the motorised trolley). Its options
are the rollout's, the walk's and the trolley's (composed, :mod:`devlearn.oracles.robot_parts`),
with Acroban's calibration (a hand lets go beyond 15 N: ``benchmarks/results/trolley_stage.md``),
and ``release_order``: ``"paper"`` (``joints.toml``, the order that agrees
with the paper's text), ``"eleven-groups"`` (``joints-eleven-groups.toml``, devlearn's earlier
order) or ``"tip-first"`` (``joints-tip-first.toml``, the paper's groups released tip to trunk);
the tables say why. Its fitness scale is the standing CoM height, as for any MuJoCo robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from ..joints import JointTable, acroban_joints
from ..registry import oracles
from .mujoco_oracle import MujocoOracle, raw_option
from .robot_parts import options_class


@dataclass(frozen=True)
class ReleaseOrder:
    """The release order of Acroban's joint table: ``"paper"``, ``"eleven-groups"`` or
    ``"tip-first"`` (the paper's order reversed: the control that separates the order of release
    from the clock)."""

    release_order: Literal["paper", "eleven-groups", "tip-first"] = "paper"


CALIBRATION = {"grip_strength": 15.0}  # N on one hand before it lets go (trolley_stage.md)


@oracles.register("acroban")
class AcrobanOracle(MujocoOracle):
    """Acroban in MuJoCo (17 servos, passive arms, motorised trolley): distance walked in t_end."""

    name = "acroban"
    own_options = (ReleaseOrder,)
    own_defaults = CALIBRATION

    def _load_table(self, options: Any) -> JointTable:
        # read before the options are built (the table decides which exist): from the raw options
        return acroban_joints(raw_option(options, "release_order") or "paper")

    @classmethod
    def default_options_class(cls) -> type:
        return options_class(f"{cls.__name__}Options", acroban_joints("paper"), cls.own_options, cls.own_defaults)


def acroban_options() -> type:
    """The options class of the ``acroban`` oracle (its paper-order table's)."""
    return AcrobanOracle.default_options_class()
