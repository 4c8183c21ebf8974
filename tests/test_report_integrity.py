"""A report covers every run of its campaign, or says which it leaves out: the campaign's seals are
checked as a rerun checks them; a run missing or damaged is refused in one line (exit 1) naming it,
unless --allow-incomplete, which reports the whole runs and lists the others in the report and on
stderr."""

import json
import shutil

import pandas as pd
import pytest

from devlearn.campaign.directory import CampaignDirectory
from devlearn.cli import main
from devlearn.errors import DamagedError, DevlearnWarning
from devlearn.report import make_report

CAMPAIGN = """
[campaign]
name = "integrity"

[grid]
oracle = "synthetic"
cases = ["case1", "case2"]
seeds = 2
iterations = 2

[[grid.optimizers]]
name = "hill-climber"
options = { initial_samples = 6, batch_size = 3 }
"""
CASE2 = ["hill-climber__gradient__case2__seed0", "hill-climber__gradient__case2__seed1"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    root = tmp_path_factory.mktemp("integrity")
    (root / "c.toml").write_text(CAMPAIGN)
    assert main(["campaign", str(root / "c.toml"), "--out", str(root / "c"), "--no-progress"]) == 0
    return root / "c"


@pytest.fixture
def campaign(finished, tmp_path):
    out = tmp_path / "c"
    shutil.copytree(finished, out, ignore=shutil.ignore_patterns("report", ".campaign.lock"))
    return out


def _report(args, capsys):
    code = main(["report", *map(str, args), "--format", "md", "--resamples", "200"])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_missing_dataset_partition_is_refused_naming_its_runs(campaign, capsys):
    shutil.rmtree(campaign / "dataset" / "evaluations" / "optimizer=hill-climber" / "case=case2")
    code, _, err = _report([campaign], capsys)
    line = err.strip()
    assert code == 1 and "\n" not in line and "Traceback" not in line, err
    assert "2 of 4 runs are missing or damaged" in line
    assert all(r in line for r in CASE2) and "evaluations" in line and "missing" in line
    assert "rerun the same devlearn campaign command to repair them" in line and "--allow-incomplete" in line
    assert not (campaign / "report").exists()


def test_allow_incomplete_reports_the_whole_runs_and_lists_the_others(campaign, capsys):
    shutil.rmtree(campaign / "dataset" / "evaluations" / "optimizer=hill-climber" / "case=case2")
    code, _, err = _report([campaign, "--allow-incomplete"], capsys)
    assert code == 0, err
    warning = [line for line in err.splitlines() if "warning" in line]
    assert len(warning) == 1 and "2 of 4 runs are missing or damaged and left out of the report" in warning[0]
    assert all(r in warning[0] for r in CASE2)
    md = (campaign / "report" / "report.md").read_text()
    assert "2 of 4 runs complete" in md and "4 of 4" not in md
    missing = md.split("## Missing or damaged runs")[1].split("\n## ")[0]
    for r in CASE2:
        assert f"| {r} | " in missing
    assert "evaluations" in missing and "rerun the same devlearn campaign command" in missing
    runs = pd.read_csv(campaign / "report" / "tables" / "runs.csv")
    assert sorted(runs["case"]) == ["case1", "case1"]  # every table covers the same runs
    assert set(pd.read_csv(campaign / "report" / "tables" / "summary.csv")["case"]) == {"case1"}


def test_a_damaged_run_file_or_an_unfinished_run_is_named(campaign, capsys):
    (campaign / "runs" / CASE2[0] / "checkpoint.pkl").write_bytes(b"garbage")
    (campaign / "verified" / f"{CASE2[1]}.json").unlink()
    (campaign / "runs" / CASE2[1] / "summary.json").unlink()  # as if killed before it finished
    with pytest.raises(DamagedError) as exc:
        make_report(campaign, formats=("md",), n_resamples=200)
    msg = str(exc.value)
    assert f"{CASE2[0]} (runs/{CASE2[0]}/checkpoint.pkl changed since it was sealed)" in msg
    assert f"{CASE2[1]} (not finished)" in msg
    with pytest.warns(DevlearnWarning, match="2 of 4 runs"):
        res = make_report(campaign, formats=("html",), n_resamples=200, allow_incomplete=True)
    assert len(res.tables["runs"]) == 2
    assert "<strong>Warning: 2 of 4 runs of the grid are left out" in (res.path / "report.html").read_text()


def test_a_finished_run_without_a_seal_is_reported_and_said_unchecked(campaign, capsys):
    """Directories written before seals (and a campaign killed between a run's end and its seal)
    still report; the report says which runs it could not check against a seal."""
    shutil.rmtree(campaign / "verified")
    code, _, err = _report([campaign], capsys)
    assert code == 0, err
    md = (campaign / "report" / "report.md").read_text()
    assert "4 of 4 runs complete" in md
    assert "4 runs have no seal" in md and "rerun the same devlearn campaign command to seal them" in md
    (campaign / "dataset" / "runs" / "optimizer=hill-climber" / "case=case1" / "hill-climber__gradient__case1__seed0.parquet"
     ).unlink()
    code, _, err = _report([campaign], capsys)
    assert code == 1 and "hill-climber__gradient__case1__seed0 (finished, but its dataset lacks its runs file)" in err


def test_a_whole_campaign_reports_as_before(campaign, capsys):
    code, out, err = _report([campaign], capsys)
    assert code == 0 and "warning" not in err, err
    md = (campaign / "report" / "report.md").read_text()
    assert "4 of 4 runs complete" in md and "Missing or damaged runs" not in md and "no seal" not in md
    assert json.loads(out)["report"] == str(campaign / "report")


def test_the_report_uses_the_campaigns_own_seal_check(campaign, monkeypatch):
    calls = []
    real = CampaignDirectory.damaged_files

    def spy(self, run):
        calls.append(run)
        return real(self, run)

    monkeypatch.setattr(CampaignDirectory, "damaged_files", spy)
    make_report(campaign, formats=("md",), n_resamples=200)
    assert len(calls) == 4
