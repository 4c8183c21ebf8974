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

import dataclasses
import json
from collections.abc import Mapping
from typing import Any

from ..errors import ConfigError
from ..joints import JointTable
from ..registry import primitives
from . import accel_rbf, dmp  # noqa: F401  (registration)
from .base import Primitive
from .bezier_cpg import KEYPOINTS, N_KEYPOINTS, PARAMS_PER_JOINT, PERIOD, PHASE, BezierCPG, Curve, cpg_targets

DEFAULT = "bezier-cpg"

__all__ = ["DEFAULT", "KEYPOINTS", "N_KEYPOINTS", "PARAMS_PER_JOINT", "PERIOD", "PHASE", "BezierCPG", "Curve",
           "Primitive", "build_primitive", "choose_primitive", "cpg_targets", "refuse_primitive_keys"]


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


def refuse_primitive_keys(raw: Any, accepted: set[str], joints: JointTable, owner: str) -> None:
    """A primitive's option given as one of the oracle's (``frequency=2``) is one line saying where
    it goes (``primitive_options={frequency = 2}``), rather than a bare "unknown option": the
    oracle's options and the primitive's are two owners, and a run sets each in its own place."""
    if not isinstance(raw, Mapping):
        return
    name = raw.get("primitive") or joints.primitive_spec[0]
    try:
        fields = {f.name for f in dataclasses.fields(primitives.get(str(name)).Options)}
    except ConfigError:
        return  # an unknown primitive is refused where it is built, with the list of primitives
    for key, value in raw.items():
        k = str(key).replace("-", "_")
        if k not in accepted and k in fields:
            shown = value if isinstance(value, (int, float)) or _is_number(value) else json.dumps(str(value))
            raise ConfigError(f"{owner} option {k!r}", f"is an option of the primitive {name!r}, not of the oracle",
                              f"primitive_options={{{k} = {shown}}}")


def _is_number(value: Any) -> bool:
    try:
        float(value)
    except (TypeError, ValueError):
        return False
    return True
