"""The small synthetic campaign and the CLI call that the campaign fault tests share."""

from devlearn.cli import main

CAMPAIGN = """
[campaign]
name = "faults"

[grid]
oracle = "synthetic"
cases = ["case1", "case2"]
seeds = 1
iterations = 2

[[grid.optimizers]]
name = "hill-climber"
options = { initial_samples = 6, batch_size = 3 }

[[grid.schedules]]
name = "gradient"
"""


def cli(args, capsys):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err
