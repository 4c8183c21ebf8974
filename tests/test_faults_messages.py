"""Messages that name the right thing: a complex gym action, a campaign's unknown names, the task's
failure word in a report's methods, a holder without a pid yet, articles, and a signed zero
(docs/faults.md)."""

import warnings
from pathlib import Path

import numpy as np
import pytest

from devlearn.errors import ConfigError, InUseError, with_article
from devlearn.narrative import format_value

CAMPAIGN = """
[campaign]
name = "names"

[grid]
oracle = "synthetic"
cases = ["case1"]
seeds = 1
iterations = 1

[[grid.optimizers]]
name = "hill-climber"

[[grid.schedules]]
name = "gradient"
"""


def test_a_complex_gym_action_is_refused_not_cast():
    pytest.importorskip("gymnasium")
    from devlearn.gym import RobotEnv

    env = RobotEnv(t_end=0.1, threads=1)
    env.reset(seed=0)
    action = np.zeros(17, dtype=complex)
    action[0] = 0.1 + 0.5j
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a ComplexWarning would be raised here
        with pytest.raises(ConfigError, match=r"^action: must be real numbers, got complex values"):
            env.step(action)
    assert env.steps == 0


@pytest.mark.parametrize("old, new, where", [
    ('name = "hill-climber"', 'name = "hill-clmber"', "[[grid.optimizers]][0] name: unknown name 'hill-clmber'"),
    ('name = "gradient"', 'name = "gradiant"', "[[grid.schedules]][0] name: unknown name 'gradiant'"),
    ('oracle = "synthetic"', 'oracle = "synthtic"', "[grid] oracle: unknown name 'synthtic'"),
])
def test_an_unknown_name_in_a_campaign_names_the_file(tmp_path, old, new, where):
    from devlearn.campaign import load_campaign

    f = tmp_path / "names.toml"
    f.write_text(CAMPAIGN.replace(old, new))
    with pytest.raises(ConfigError) as exc:
        load_campaign(f)
    assert str(exc.value).startswith(f"{f}: {where}"), exc.value


def test_the_methods_of_a_report_use_the_task_s_failure_word():
    from devlearn.report import formatting as fmt
    from devlearn.report.document import Document, to_markdown
    from devlearn.report.sections import methods

    doc = Document("t")
    methods(doc, 5, 100, 0, 0.05, fmt.Words(unit="", failure="left its range"))
    text = to_markdown(doc)
    assert "Failure rate per iteration" in text and "Fall rate" not in text and "stayed up" not in text


def test_small_words():
    assert str(InUseError(Path("d"), "run", "")) == ("d: in use by another devlearn run (its pid not yet written: it is "
                                                     "starting); wait for it to finish, or choose another --out")
    assert "(pid 12)" in str(InUseError(Path("d"), "run", "12"))
    assert with_article("object") == "an object" and with_article("dict") == "a dict"
    assert format_value(-0.0001, "m") == "0.0 cm" and format_value(-1e-5, "") == "-1e-05"
    assert format_value(-0.0, "") == "0" and format_value(-0.02, "m") == "-2.0 cm"


def test_a_function_returning_an_object_says_an_object():
    from devlearn.blackbox import as_value

    with pytest.raises(TypeError, match=r"the function returned an object \("):
        as_value(object())


def test_ngopt_takes_the_run_s_evaluations_as_its_budget(tmp_path):
    pytest.importorskip("nevergrad")
    import json

    from devlearn.run import RunConfig, build, run

    cfg = RunConfig(oracle="synthetic", optimizer="ng:NGOpt", evaluations=60, iterations=None)
    run(cfg, tmp_path / "r")
    assert json.loads((tmp_path / "r" / "manifest.json").read_text())["resolved_options"]["optimizer"]["budget"] == 60
    with pytest.raises(ConfigError, match=r"option 'budget': nevergrad's NGOpt needs a budget.*--evaluations N"):
        build(RunConfig(oracle="synthetic", optimizer="ng:NGOpt", iterations=2))
