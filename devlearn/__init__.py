"""devlearn: developmental motor learning with maturational constraints.

The developmental loop separates a fitness **oracle**, a maturation **schedule** (the clock psi)
and an interchangeable **optimizer**, all chosen by name from one registry (:mod:`devlearn.registry`).
See the README for the architecture and ``docs/`` for plugin how-tos.
"""

__version__ = "0.1.0"

from .blackbox import MinimizeResult, minimize
from .box import Box
from .errors import ConfigError, DevlearnError
from .evaluation import Evaluation, Status
from .maturation import CASES, MaturationCase, MotorSpace, ParameterLayout, motor_space_fraction

__all__ = [
    "Box", "CASES", "ConfigError", "DevlearnError", "Evaluation", "MaturationCase", "MotorSpace",
    "MinimizeResult", "ParameterLayout", "Status", "minimize", "motor_space_fraction", "__version__",
]
