"""A joint table is read strictly: every section belongs to an owner (the table, the primitive, the
task, a registered attachment, a plugin's included) that checks it, whichever oracle reads it, and a
section or key no owner claims is one line, exit 2 (docs/faults.md)."""

import time
from pathlib import Path

import pytest

from devlearn.cli import main
from devlearn.errors import ConfigError
from devlearn.joints import JointTable, models_dir

ACROBAN = models_dir() / "acroban" / "joints.toml"
ARM = models_dir() / "arm" / "joints.toml"


def copy(tmp_path: Path, source: Path, old: str, new: str) -> Path:
    text = source.read_text()
    assert old in text
    f = tmp_path / "joints.toml"
    f.write_text(text.replace(old, new, 1))
    if source.parent == ACROBAN.parent:  # the copy's MJCF beside it, as in the original's folder
        (tmp_path / "acroban.xml").symlink_to(source.parent / "acroban.xml")
    return f


@pytest.mark.parametrize("source, old, new, expect", [
    (ACROBAN, "[trolley]", "[trolly]", "unknown section [trolly]"),
    (ARM, "[primitive]", "[primitve]", "unknown section [primitve]"),
    (ARM, 'name = "reach"', 'name = "raech"', "[task] name: unknown name 'raech'"),
    (ARM, 'root = "base"', 'roots = "base"', "[model]: unknown keys ['roots']"),
    (ARM, "end_effector = ", "end_efector = ", "[task] option 'end_efector': unknown option"),
])
def test_a_misspelt_section_or_key_is_refused_by_every_oracle(tmp_path, source, old, new, expect, capsys):
    f = copy(tmp_path, source, old, new)
    with pytest.raises(ConfigError, match=expect.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")):
        JointTable.from_toml(f)
    oracles = ["arm", "mjcf"] if source == ARM else ["mjcf"]
    for oracle in oracles:
        code = main(["evaluate", "--oracle", oracle, "--oracle-opt", f"joints={f}", "--neutral"])
        err = capsys.readouterr().err
        assert code == 2 and expect in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err


def test_the_accepted_sections_list_every_owner(tmp_path):
    f = copy(tmp_path, ARM, "[primitive]", "[primitve]")
    with pytest.raises(ConfigError) as exc:
        JointTable.from_toml(f)
    for section in ("[joint]", "[model]", "[cpg]", "[primitive]", "[task]", "[trolley]"):
        assert section in str(exc.value)


def test_a_plugin_attachment_owns_its_section(tmp_path, monkeypatch):
    from devlearn.attachments.base import Attachment
    from devlearn.registry import attachments

    class Harness(Attachment):
        name = "harness"
        keys = ("body",)
        Options = object

        def add_sensors(self, build):  # pragma: no cover - never compiled here
            pass

        def bind(self, facts, options, task):  # pragma: no cover
            pass

    attachments.get("trolley")  # the built-ins first
    monkeypatch.setitem(attachments._entries, "harness", type(attachments._entries["trolley"])(
        "harness", Harness, "a harness", "test"))
    f = tmp_path / "joints.toml"
    f.write_text(ARM.read_text() + '\n[harness]\nbody = "base"\n')
    assert JointTable.from_toml(f).extra["harness"] == {"body": "base"}
    f.write_text(ARM.read_text() + '\n[harness]\nbdy = "base"\n')
    with pytest.raises(ConfigError, match=r"\[harness\]: unknown keys \['bdy'\]"):
        JointTable.from_toml(f)


def test_the_shipped_tables_read():
    for f in models_dir().glob("*/joints*.toml"):
        JointTable.from_toml(f)


def test_the_duplicate_name_check_is_linear():
    from devlearn.coordinates import CoordinateLayout

    t0 = time.perf_counter()
    CoordinateLayout.of(30000, 0.0, 1.0)
    assert time.perf_counter() - t0 < 5  # it took 49 s, the names counted once per name
    with pytest.raises(ConfigError, match=r"duplicate joint names \['a'\]"):
        CoordinateLayout.of(3, 0.0, 1.0, names=["a", "b", "a"])
