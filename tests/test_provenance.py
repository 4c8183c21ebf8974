"""A run's provenance names the CPU model: records are exact under one devlearn and one MuJoCo on
one CPU model, so a kept record that a rerun does not reproduce must say on which CPU each was made."""

from pathlib import Path

import pytest

from devlearn.campaign.directory import _versions
from devlearn.provenance import cpu_model, provenance


def test_the_cpu_model_is_recorded_with_the_machine():
    assert provenance()["machine"]["cpu"] == cpu_model()
    info = Path("/proc/cpuinfo")
    if not info.is_file():
        pytest.skip("no /proc/cpuinfo: the platform's own word is recorded")
    names = [line.split(":", 1)[1].strip() for line in info.read_text().splitlines()
             if line.lower().startswith("model name")]
    if not names or not names[0]:
        pytest.skip("/proc/cpuinfo names no model: the platform's own word is recorded")
    assert cpu_model() == names[0]


def test_versions_name_the_cpu_or_say_it_was_not_recorded():
    new = {"devlearn": "0.1.0", "git_commit": "cae2afbbb99", "libraries": {"mujoco": "4.0.1"},
           "machine": {"cpu": "Intel Xeon"}}
    assert _versions(new) == "devlearn 0.1.0 (cae2afb), MuJoCo 4.0.1 on Intel Xeon"
    old = {**new, "machine": {"platform": "Linux", "processor": "x86_64", "node": "vm"}}  # before the CPU
    assert _versions(old) == "devlearn 0.1.0 (cae2afb), MuJoCo 4.0.1 on an unrecorded CPU"
    assert _versions(None) == "unrecorded versions"
