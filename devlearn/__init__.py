"""devlearn: developmental motor learning with maturational constraints.

The developmental loop separates a fitness **oracle**, a maturation **schedule** (the clock psi)
and an interchangeable **optimizer**, all chosen by name from one registry (:mod:`devlearn.registry`).
See the README for the architecture and ``docs/`` for plugin how-tos.
"""

__version__ = "0.1.0"

from typing import TYPE_CHECKING, Any

from .box import Box
from .errors import ConfigError, DevlearnError
from .evaluation import Evaluation, Status
from .maturation import CASES, MaturationCase, MotorSpace, ParameterLayout, motor_space_fraction

if TYPE_CHECKING:
    from .blackbox import MinimizeResult, minimize


def __getattr__(name: str) -> Any:
    """``minimize`` and ``MinimizeResult`` are imported on first use: :mod:`devlearn.blackbox` imports
    ``scipy.optimize``, most of ``import devlearn``'s time, which a run of the CLI never needs."""
    if name in ("minimize", "MinimizeResult"):
        from . import blackbox

        return getattr(blackbox, name)
    raise AttributeError(f"module 'devlearn' has no attribute {name!r}")


__all__ = [
    "Box", "CASES", "ConfigError", "DevlearnError", "Evaluation", "MaturationCase", "MotorSpace",
    "MinimizeResult", "ParameterLayout", "Status", "minimize", "motor_space_fraction", "__version__",
]
