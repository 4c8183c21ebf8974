"""What a joint table composes: its task, its attachments, and the options of the three.

A MuJoCo oracle is the rollout (:class:`~devlearn.oracles.rollout_options.RolloutOptions`), the
run's choice of task and primitive (:class:`~devlearn.oracles.rollout_options.RobotChoice`), its
noise (:class:`~devlearn.oracles.noise.NoiseOptions`), the
task the table's ``[task]`` names (or the run's ``task``) (``name``, default ``walk-forward``; its other keys are the
task's option defaults for this robot) and one attachment per section a registered attachment
owns (``[trolley]``). Their options form one flat class (:func:`devlearn.options.compose_options`),
so a run still names each as ``key=value``, and each part checks its own.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

from ..attachments.base import Attachment, table_attachments
from ..errors import ConfigError
from ..joints import JointTable
from ..options import build_options, compose_options, options_as_dict
from ..registry import tasks
from ..tasks.base import Task
from .noise import NoiseOptions
from .rollout_options import RobotChoice, RolloutOptions

DEFAULT_TASK = "walk-forward"  # a table without [task]: every table was a walking robot's before tasks had names


def task_class(table: JointTable | None) -> type[Task]:
    """The task class the table's ``[task] name`` names (a ConfigError listing the tasks if unknown);
    the default task's for ``None``."""
    if table is None:
        return tasks.get(DEFAULT_TASK)
    section = table.extra.get("task", {})
    if not isinstance(section, Mapping):
        raise ConfigError(f"{table.source} [task]", "must be a table", ["name = \"walk-forward\""])
    name = section.get("name", DEFAULT_TASK)
    try:
        return tasks.get(str(name))
    except ConfigError as exc:
        raise ConfigError(f"{table.source} [task] name", exc.problem, exc.accepted) from None


def with_task(table: JointTable, name: str | None, where: str) -> JointTable:
    """``table`` with the run's task (``name``; None: the table as it is). The table's ``[task]``
    option defaults stay when it names the same task and go when another: they are that task's."""
    if name is None:
        return table
    if not isinstance(name, str):
        raise ConfigError(where, f"must be a task's name (a string), got {name!r}", tasks.names())
    try:
        tasks.get(name)
    except ConfigError as exc:
        raise ConfigError(where, exc.problem, exc.accepted) from None
    section = table.extra.get("task", {})
    kept = dict(section) if isinstance(section, Mapping) and section.get("name", DEFAULT_TASK) == name else {}
    return dataclasses.replace(table, extra={**table.extra, "task": {**kept, "name": name}})


def task_defaults(table: JointTable, task_cls: type[Task]) -> dict[str, Any]:
    """The task's option defaults the table's ``[task]`` gives, converted and checked."""
    section = {k: v for k, v in table.extra.get("task", {}).items() if k != "name"}
    if not section:
        return {}
    built: Any = build_options(task_cls.Options, section, owner=f"{table.source} [task]")
    return {k: v for k, v in options_as_dict(built).items() if k in section}


def options_class(name: str, table: JointTable, extra: Sequence[type] = (),
                  defaults: Mapping[str, Any] | None = None) -> type:
    """The flat options class of a robot: the rollout's, its noise's, its task's, its attachments',
    then ``extra`` (an oracle's own fields); ``defaults`` (an oracle's calibration) over the table's
    ``[task]``."""
    task_cls = task_class(table)
    parts = [RolloutOptions, RobotChoice, NoiseOptions, task_cls.Options, *(a.Options for a in attachments_of(table)), *extra]
    return compose_options(name, parts, {**task_defaults(table, task_cls), **dict(defaults or {})})


def attachments_of(table: JointTable) -> tuple[Attachment, ...]:
    """The table's attachments, their sections checked."""
    return table_attachments(table.extra, str(table.source))


def task_of(table: JointTable, options: Any) -> Task:
    """The table's task under ``options`` (composed options holding the task's part)."""
    cls = task_class(table)
    return cls(options.part(cls.Options) if hasattr(options, "part") else
               cls.Options(**{f.name: getattr(options, f.name) for f in dataclasses.fields(cls.Options)}))
