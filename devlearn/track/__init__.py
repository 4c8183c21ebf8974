"""Following runs in an experiment tracker (``--track mlflow``), beside their records.

A tracker is told what a run directory already holds -- the run's config, then each iteration's
figures through the loop's per-iteration hook (``on_iteration`` of :func:`devlearn.run.run`), then
the finished run's ``summary.json`` and ``best.json`` -- and is never asked for anything back, so the
records are the same with and without one. It logs once per iteration, not per rollout: a batch
of rollouts costs seconds, a logged iteration a millisecond or so.

A tracker's own fault (a store that stops answering) never stops a run: it is said in one warning
line and that run is tracked no further. Its library is imported only when a tracker is asked for;
a missing one is one :class:`~devlearn.errors.ConfigError` line naming the extra to install.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

from ..errors import ConfigError

TRACKERS = ("mlflow",)


class RunSink(Protocol):
    """One run as a tracker follows it."""

    def on_iteration(self, rec: Any) -> None:
        """An iteration ended (an :class:`~devlearn.loop.IterationRecord`, already checkpointed)."""

    def finish(self, status: str) -> None:
        """The run ended: ``"FINISHED"`` (its results written), ``"FAILED"`` or ``"KILLED"`` (stopped)."""


class Tracker(Protocol):
    """Where runs are followed: one sink per run."""

    def sink(self, name: str, config: dict[str, Any], run_dir: Path, tags: dict[str, str] | None = None) -> RunSink:
        """A sink for the run ``name`` recorded in ``run_dir`` with ``config`` (``RunConfig.to_json()``)."""
        ...


def make_tracker(name: str, *, experiment: str | None = None) -> Tracker:
    """The tracker ``name`` (one of :data:`TRACKERS`), opened now, so that a missing library or an
    unreachable store is refused before a run starts. ``experiment``: where its runs go (default:
    the tracker's own default, e.g. ``MLFLOW_EXPERIMENT_NAME`` or ``devlearn``)."""
    if name not in TRACKERS:
        raise ConfigError("--track", f"unknown tracker {name!r}", TRACKERS)
    from .mlflow_sink import MlflowTracker

    return MlflowTracker(experiment=experiment)


def flatten(config: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"optimizer_options": {"batch_size": 6}}`` -> ``{"optimizer_options.batch_size": 6}``: a
    tracker's parameters are flat; an empty table is kept as ``{}`` so that its key still shows."""
    out: dict[str, Any] = {}
    for k, v in config.items():
        if isinstance(v, dict) and v:
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


__all__ = ["TRACKERS", "RunSink", "Tracker", "flatten", "make_tracker"]
