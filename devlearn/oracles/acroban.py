"""The ``acroban`` oracle: the shipped Acroban model with its trolley (paper III, IV).

One configuration of :class:`~devlearn.oracles.mujoco_oracle.MujocoOracle`: the MJCF
``models/acroban/acroban.xml`` and its joint table ``models/acroban/joints.toml`` (17 actuated
joints in release order, 8 groups; passive arms holding the motorised trolley). Options are those
of every MuJoCo oracle (:class:`~devlearn.oracles.mujoco_oracle.RolloutOptions`) and
``release_order``: ``"paper"`` (``joints.toml``, the order that agrees with the paper's text) or
``"eleven-groups"`` (``joints-eleven-groups.toml``, devlearn's earlier order); the tables say why.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..joints import JointTable, acroban_joints
from ..registry import oracles
from .mujoco_oracle import MujocoOracle, RolloutOptions


@dataclass(frozen=True)
class AcrobanOptions(RolloutOptions):
    release_order: Literal["paper", "eleven-groups"] = "paper"


@oracles.register("acroban")
class AcrobanOracle(MujocoOracle):
    """Acroban in MuJoCo (17 servos, passive arms, motorised trolley): distance walked in t_end."""

    Options = AcrobanOptions
    name = "acroban"

    def _load_table(self) -> JointTable:
        return acroban_joints(self.options.release_order)
