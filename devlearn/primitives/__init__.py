"""Motor primitives: how a joint's parameters become its target angle over time.

The contract is :class:`~devlearn.primitives.base.Primitive`; the built-in primitives register in
:data:`devlearn.registry.primitives` (entry-point group ``devlearn.primitives``):

* ``bezier-cpg`` (the default): the paper's periodic Bézier CPG (IV-A1), :mod:`.bezier_cpg`;
* ``dmp``: a discrete dynamical movement primitive per joint, :mod:`.dmp`;
* ``accel-rbf``: accelerations as Gaussians in time (Stulp & Oudeyer 2017), :mod:`.accel_rbf`.

The CPG's module-level names (:func:`cpg_targets`, :data:`PARAMS_PER_JOINT`, ...) stay importable
from here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..joints import JointTable
from ..registry import primitives
from . import accel_rbf, dmp  # noqa: F401  (registration)
from .base import Primitive
from .bezier_cpg import KEYPOINTS, N_KEYPOINTS, PARAMS_PER_JOINT, PERIOD, PHASE, BezierCPG, Curve, cpg_targets

DEFAULT = "bezier-cpg"

__all__ = ["DEFAULT", "KEYPOINTS", "N_KEYPOINTS", "PARAMS_PER_JOINT", "PERIOD", "PHASE", "BezierCPG", "Curve",
           "Primitive", "build_primitive", "choose_primitive", "cpg_targets"]


def build_primitive(name: str, joints: JointTable, options: Any = None) -> Primitive:
    """The primitive registered as ``name`` for ``joints``; an unknown name lists the valid ones."""
    return primitives.get(name)(joints, options)


def choose_primitive(joints: JointTable, name: str | None, options: Mapping[str, Any] | None) -> tuple[str, dict[str, Any]]:
    """The primitive a run drives ``joints`` with, and its options, by one rule for every oracle: the
    run's ``name`` (None: the table's ``[primitive]``); the run's ``options`` replace the table's
    when the run names a primitive, else they are merged over them. A per-run option always wins
    over the table, since the run is what the records describe."""
    table_name, table_options = joints.primitive_spec
    if name is not None:
        return name, dict(options or {})
    return table_name, {**table_options, **dict(options or {})}
