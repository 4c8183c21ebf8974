"""Fitness oracles. Importing this package registers the built-in oracles."""

from .base import Oracle
from . import synthetic  # noqa: F401  (registration)
from . import mujoco_oracle, acroban  # noqa: F401  (registration; mujoco itself is imported lazily)
from . import function  # noqa: F401  (registration)

__all__ = ["Oracle"]
