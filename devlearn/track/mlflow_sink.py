"""The MLflow tracker: each run an MLflow run, its config as parameters, each iteration's figures as
metrics (step = iteration), its ``summary.json`` and ``best.json`` as artifacts when it finishes.

* **Where**: ``MLFLOW_TRACKING_URI``, else a local file store ``./mlruns``. MLflow 3 refuses a file
  store unless ``MLFLOW_ALLOW_FILE_STORE`` is set (it recommends a database); devlearn sets it for a
  file store when it is unset, since a directory needs no database server and mlflow-skinny reads it.
* **Which experiment**: the campaign's name for a campaign, else ``MLFLOW_EXPERIMENT_NAME`` or
  ``devlearn``.
* **Metrics**: ``best_fitness`` and ``batch_max_fitness`` (left out at a step where no rollout stood:
  NaN is no figure), ``psi`` (the batch's clock), ``psi_next``, ``n_released``, ``fall_rate``,
  ``evaluations`` and ``batch_size``.
* **A resumed run** continues its unfinished MLflow run (found by its run directory and config hash tags);
  iterations redone after a kill are logged again, with the same values (records are deterministic).
* Calls go through one :class:`~mlflow.tracking.MlflowClient` under a lock: a campaign's runs are
  driven in threads, and the client holds no active run, so no global state is shared.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
import warnings
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import ConfigError, DevlearnWarning
from ..provenance import config_hash
from ..rundir import BEST, SUMMARY
from . import flatten

INSTALL = 'pip install "devlearn[track]"'
DEFAULT_STORE = "mlruns"
DEFAULT_EXPERIMENT = "devlearn"
MAX_VALUE = 6000  # MLflow's longest parameter value
BATCH = 100  # MLflow's most parameters per call
RUN_DIR_TAG, HASH_TAG = "devlearn.run_dir", "devlearn.config_hash"


def _is_file_store(uri: str) -> bool:
    return uri.startswith("file:") or "://" not in uri and not uri.startswith(("sqlite:", "databricks", "postgresql"))


class MlflowTracker:
    """Opens the store and the experiment at once: a missing mlflow or a bad store is refused before
    any run starts."""

    def __init__(self, experiment: str | None = None, uri: str | None = None):
        try:
            from mlflow.tracking import MlflowClient
        except ImportError:
            raise ConfigError("--track mlflow", "mlflow is not installed", INSTALL) from None
        uri = uri or os.environ.get("MLFLOW_TRACKING_URI") or Path(DEFAULT_STORE).resolve().as_uri()
        if _is_file_store(uri):
            os.environ.setdefault("MLFLOW_ALLOW_FILE_STORE", "true")
        self.uri = uri
        self.experiment = experiment or os.environ.get("MLFLOW_EXPERIMENT_NAME") or DEFAULT_EXPERIMENT
        self.lock = threading.Lock()
        try:
            self.client = MlflowClient(tracking_uri=uri)
            found = self.client.get_experiment_by_name(self.experiment)
            self.experiment_id = found.experiment_id if found else self.client.create_experiment(self.experiment)
        except Exception as exc:  # noqa: BLE001 - MLflow raises its own types and those of its stores
            raise ConfigError("--track mlflow", f"cannot open the experiment {self.experiment!r} in {uri} "
                              f"({type(exc).__name__}: {exc})", "MLFLOW_TRACKING_URI, or unset it for ./mlruns") from None

    def sink(self, name: str, config: dict[str, Any], run_dir: Path, tags: dict[str, str] | None = None) -> MlflowRunSink:
        return MlflowRunSink(self, name, config, Path(run_dir), tags or {})


class MlflowRunSink:
    """One devlearn run as an MLflow run, created at its first iteration (a run that was already
    complete, or refused, leaves no MLflow run behind)."""

    def __init__(self, tracker: MlflowTracker, name: str, config: dict[str, Any], run_dir: Path, tags: dict[str, str]):
        self.tracker, self.name, self.config, self.run_dir = tracker, name, config, run_dir.resolve()
        self.tags = {RUN_DIR_TAG: str(self.run_dir), HASH_TAG: config_hash(config), "devlearn.version": __version__,
                     **tags}
        self.run_id: str | None = None
        self.broken = False

    def _call(self, what: str, fn, *args, **kwargs) -> Any:
        """A client call; its failure is one warning and the end of this run's tracking, never the run's."""
        if self.broken:
            return None
        try:
            with self.tracker.lock:
                return fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - a tracker's fault must not stop a run
            self.broken = True
            warnings.warn(f"mlflow: {what} failed for run {self.name} ({type(exc).__name__}: {' '.join(str(exc).split())}); "
                          "the run goes on untracked", DevlearnWarning, stacklevel=3)
            return None

    def _start(self) -> None:
        from mlflow.entities import Param

        client = self.tracker.client
        query = (f"tags.`{RUN_DIR_TAG}` = '{self.tags[RUN_DIR_TAG]}' and tags.`{HASH_TAG}` = '{self.tags[HASH_TAG]}' "
                 "and attributes.status != 'FINISHED'")
        try:
            with self.tracker.lock:
                found: Any = client.search_runs([self.tracker.experiment_id], query, max_results=1)
        except Exception:  # noqa: BLE001 - a path the filter cannot quote is a new MLflow run, not a fault
            found = []
        if found:
            self.run_id = found[0].info.run_id
            self._call("reopening the run", client.update_run, self.run_id, status="RUNNING")
            return
        run = self._call("creating the run", client.create_run, self.tracker.experiment_id, tags=self.tags,
                         run_name=self.name)
        if run is None:
            return
        self.run_id = run.info.run_id
        params = [Param(k, _text(v)) for k, v in sorted(flatten(self.config).items())]
        for i in range(0, len(params), BATCH):
            self._call("logging the config", client.log_batch, self.run_id, params=params[i:i + BATCH])

    def on_iteration(self, rec: Any) -> None:
        from mlflow.entities import Metric

        if self.run_id is None and not self.broken:
            self._start()
        if self.run_id is None:
            return
        now = int(time.time() * 1000)
        figures = {"best_fitness": rec.best_fitness, "batch_max_fitness": rec.batch_max_fitness, "psi": rec.psi,
                   "psi_next": rec.psi_next, "n_released": rec.n_released, "fall_rate": rec.fall_rate,
                   "evaluations": rec.evaluations, "batch_size": len(rec.results)}
        metrics = [Metric(k, float(v), now, int(rec.iteration)) for k, v in figures.items()
                   if v is not None and math.isfinite(float(v))]
        self._call("logging an iteration", self.tracker.client.log_batch, self.run_id, metrics=metrics)

    def finish(self, status: str) -> None:
        if self.run_id is None:
            return
        if status == "FINISHED":
            for name in (SUMMARY, BEST):
                if (self.run_dir / name).is_file():
                    self._call(f"logging {name}", self.tracker.client.log_artifact, self.run_id, str(self.run_dir / name))
        self._call("ending the run", self.tracker.client.set_terminated, self.run_id, status)


def _text(v: Any) -> str:
    s = v if isinstance(v, str) else json.dumps(v, sort_keys=True)
    return s if len(s) <= MAX_VALUE else s[:MAX_VALUE - 3] + "..."


__all__ = ["INSTALL", "MlflowRunSink", "MlflowTracker"]
