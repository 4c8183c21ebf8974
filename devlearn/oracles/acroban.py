"""The ``acroban`` oracle: the shipped Acroban model with its trolley (paper III, IV).

One configuration of :class:`~devlearn.oracles.mujoco_oracle.MujocoOracle`: the MJCF
``models/acroban/acroban.xml`` and its joint table ``models/acroban/joints.toml`` (17 actuated
joints in release order, 8 groups; passive arms holding the motorised trolley). Its options
(:class:`~devlearn.oracles.rollout_options.AcrobanOptions`) are the rollout's and the trolley's,
with Acroban's defaults, and ``release_order``: ``"paper"`` (``joints.toml``, the order that agrees
with the paper's text), ``"eleven-groups"`` (``joints-eleven-groups.toml``, devlearn's earlier
order) or ``"tip-first"`` (``joints-tip-first.toml``, the paper's groups released tip to trunk);
the tables say why. Its fitness scale is the standing CoM height, as for any MuJoCo robot.
"""

from __future__ import annotations

from typing import Any

from ..joints import JointTable, acroban_joints
from ..registry import oracles
from .mujoco_oracle import MujocoOracle
from .rollout_options import AcrobanOptions


@oracles.register("acroban")
class AcrobanOracle(MujocoOracle):
    """Acroban in MuJoCo (17 servos, passive arms, motorised trolley): distance walked in t_end."""

    Options = AcrobanOptions
    name = "acroban"

    def _load_table(self, options: Any) -> JointTable:
        # read before the options are built (the table decides which exist): from the raw options
        raw = options if isinstance(options, dict) else vars(options) if options is not None else {}
        return acroban_joints(raw.get("release_order", "paper"))
