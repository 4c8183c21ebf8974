"""Where the MJX backend keeps its compiled programs between processes (JAX's persistent
compilation cache): the user's own JAX setting first, else devlearn's folder in the user's cache."""

from __future__ import annotations

import pytest

from devlearn.errors import ConfigError
from devlearn.oracles.mjx import cache_dir, use_compilation_cache


def test_the_cache_is_jaxs_own_setting_else_devlearns_folder_in_the_users_cache(monkeypatch, tmp_path):
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert cache_dir() == tmp_path / "cache" / "devlearn" / "jax"
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "mine"))
    assert cache_dir() == tmp_path / "mine"


def test_turning_the_cache_on_points_jax_at_it(monkeypatch, tmp_path):
    jax = pytest.importorskip("jax", reason="the compilation cache is JAX's (pip install 'devlearn[mjx]')")
    before = jax.config.jax_compilation_cache_dir
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "programs"))
    try:
        assert use_compilation_cache() == tmp_path / "programs"
        assert (tmp_path / "programs").is_dir()
        assert jax.config.jax_compilation_cache_dir == str(tmp_path / "programs")
    finally:
        jax.config.update("jax_compilation_cache_dir", before)


def test_a_cache_folder_that_cannot_be_made_is_one_config_error_line(monkeypatch, tmp_path):
    pytest.importorskip("jax", reason="the compilation cache is JAX's (pip install 'devlearn[mjx]')")
    (tmp_path / "file").write_text("in the way")
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "file" / "programs"))
    with pytest.raises(ConfigError) as err:
        use_compilation_cache()
    assert "\n" not in str(err.value) and "JAX_COMPILATION_CACHE_DIR" in str(err.value)
