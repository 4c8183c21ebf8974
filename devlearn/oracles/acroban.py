"""The ``acroban`` oracle: the shipped Acroban model with its trolley (paper III, IV).

One configuration of :class:`~devlearn.oracles.mujoco_oracle.MujocoOracle`: the MJCF
``models/acroban/acroban.xml`` and its joint table ``models/acroban/joints.toml`` (17 actuated
joints in release order, 11 groups; passive arms holding the motorised trolley). Its options
(:class:`~devlearn.oracles.rollout_options.AcrobanOptions`) are the rollout's and the trolley's,
with Acroban's defaults.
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
        return acroban_joints()

    @property
    def fitness_scale(self) -> float:
        """2 m: farther than a fall of the 0.7 m robot can add (the paper's best gait walks 0.3 m)."""
        return 2.0
