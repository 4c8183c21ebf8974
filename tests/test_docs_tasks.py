"""The plugin task of docs/tasks.md is complete and runs as written: the test executes the page's
code block, so the page cannot drift from the task contract."""

import re
from pathlib import Path

import pytest

from devlearn import registry
from devlearn.evaluation import Status

DOC = Path(__file__).resolve().parent.parent / "docs" / "tasks.md"


def plugin_block() -> str:
    """The ```python block of the page's "A plugin task" section."""
    section = DOC.read_text().split("## A plugin task", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 1, "the section holds one code block"
    return blocks[0]


@pytest.fixture
def namespace():
    ns: dict = {"__name__": "docs_tasks_example"}
    yield ns
    registry.tasks._entries.pop("stand", None)  # the page registers its task: leave the registry as found


def test_the_pages_plugin_task_runs_as_written_on_acroban(namespace, capsys):
    exec(compile(plugin_block(), str(DOC), "exec"), namespace)
    assert "Evaluation(" in capsys.readouterr().out  # the block's last line printed the record
    oracle = namespace["oracle"]
    rec = oracle.evaluate(oracle.layout.neutral()[None], [None])[0]
    assert rec.status is Status.OK and rec.fitness == pytest.approx(1.0)  # the neutral posture stands its second
    assert oracle.score_name == "time standing" and oracle.failure == "sat down" and oracle.fitness_unit == "s"
    assert 0.3 < rec.metrics["com_height"] < 0.4 and "hand_force" in rec.metrics  # the trolley's metrics beside it


def test_the_pages_monitor_ends_a_simulation_with_the_tasks_failure(namespace):
    exec(compile(plugin_block(), str(DOC), "exec"), namespace)
    oracle = registry.oracles.get("acroban")({"task": "stand", "t_end": 1.0, "threads": 1, "min_height": 0.999})
    x = oracle.layout.neutral()
    x[1::9] = oracle.layout.joints.high  # every keypoint at the top of its range: the robot leaves its posture
    rec = oracle.evaluate(x[None], [None])[0]
    assert rec.status is Status.FAILED and rec.outcome == "sat down" and rec.fitness < 1.0
