"""The MJX backend as the oracle calls it: one device program per robot, solver settings and process; padded blocks.

:func:`rollout_params` is :meth:`~devlearn.oracles.rollout.CompiledRobot.rollout`'s counterpart:
a block of candidates in, one :class:`~devlearn.evaluation.Evaluation` per row out. Rules:

* a block is padded to :func:`~.device.bucket` rows (copies of its first row, whose records are
  dropped): every distinct batch size is a compilation of the program (tens of seconds), so the
  sizes are a fixed ladder (:func:`~.device.bucket`: powers of two and the sizes between them, up
  to the oracle's ``max_block``), and a campaign whose blocks are ``max_block`` rows pads none;
* a primitive with a device port (:func:`~.targets.device_curve`: the Bézier CPG) ships its
  parameters and the program computes the targets; another primitive's targets are computed on
  the host and ship dense;
* the program is kept per process, robot and solver settings (:data:`_KEEP` of them), as the compiled robot is:
  the loop ships a fresh copy of the oracle with every batch.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Mapping

import numpy as np

from ...evaluation import Evaluation
from ...primitives.base import Primitive
from ..rollout import CompiledRobot
from . import require, use_compilation_cache
from .device import DeviceOutput, DeviceProgram, bucket
from .replay import score
from .scoring import DeviceScore, records
from .targets import device_curve

_PROGRAMS: OrderedDict[tuple, tuple[CompiledRobot, DeviceProgram]] = OrderedDict()
_KEEP = 4  # programs kept per process: each holds its compiled functions and device buffers


def program(robot: CompiledRobot, solver: Mapping[str, float] | None = None) -> DeviceProgram:
    """The device program of ``robot`` with the solver settings ``solver`` in this process, built
    on first use."""
    require()
    settings = tuple(sorted((solver or {}).items()))
    key = (id(robot), settings)  # the entry holds the robot, so its id is not reused while the entry lives
    hit = _PROGRAMS.get(key)
    if hit is not None and hit[0] is robot:
        _PROGRAMS.move_to_end(key)
        return hit[1]
    use_compilation_cache()
    prog = DeviceProgram(robot, solver=dict(settings) or None)
    _PROGRAMS[key] = (robot, prog)
    while len(_PROGRAMS) > _KEEP:
        _PROGRAMS.popitem(last=False)
    return prog


def _pad(rows: np.ndarray, largest: int | None) -> np.ndarray:
    """``rows`` padded with copies of its first row to its bucket (whose records are dropped)."""
    n = rows.shape[0]
    size = bucket(n, largest=largest)
    return np.concatenate([rows, np.repeat(rows[:1], size - n, axis=0)]) if size > n else rows


def _cut(out: DeviceOutput, n: int) -> DeviceOutput:
    return DeviceOutput(out.sensors0[:n], out.sensors[:n], out.final[:n], out.released_step[:n])


def run_padded(prog: DeviceProgram, targets: np.ndarray, largest: int | None = None) -> DeviceOutput:
    """The device's output for ``targets`` (n, n_steps, J), stepped as a block padded to its bucket."""
    return _cut(prog.run(_pad(targets, largest)), targets.shape[0])


def rollout_params(robot: CompiledRobot, primitive: Primitive, params: np.ndarray,
                   targets: Callable[[np.ndarray], np.ndarray], largest: int | None = None,
                   scoring: str = "auto", solver: Mapping[str, float] | None = None) -> list[Evaluation]:
    """One record per row of the primitive parameters ``params`` (n, P): targets computed on the
    device when the primitive has a device port, else ``targets(params)`` on the host, shipped
    dense; scored on the device or from the trace on the host, as ``scoring`` (the oracle's
    ``mjx_scoring``) says; ``solver`` the oracle's MJX solver settings."""
    prog = program(robot, solver)
    scored = scoring == "device" or (scoring == "auto" and prog.scorable)
    curve = device_curve(primitive)
    p = np.atleast_2d(np.asarray(params, dtype=float))
    n = p.shape[0]
    if curve is None:
        out = prog.run(_pad(targets(p), largest), scored)
    else:
        out = prog.run_params(_pad(p, largest), curve, scored)
    if isinstance(out, DeviceScore):
        return records(robot, out.rows(n))
    return score(robot, _cut(out, n))
