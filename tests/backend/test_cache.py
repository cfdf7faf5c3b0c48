"""The persistent compilation cache: where it lives, `usvjax cache`, and that it changes
no number (cold and warm runs of the CLI equal bitwise)."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from usvjax.backend import cache
from usvjax.cli import main


@pytest.fixture
def cache_env(tmp_path, monkeypatch):
    """A cache root of the test's own, with the suite's JAX cache variable out of the way."""
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    monkeypatch.setenv("USVJAX_CACHE_DIR", str(tmp_path / "c"))
    return tmp_path / "c"


def test_the_folder_follows_the_variables(tmp_path, monkeypatch):
    monkeypatch.delenv("USVJAX_CACHE_DIR", raising=False)
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_root() == tmp_path / "xdg" / "usvjax"
    assert cache._folder() == tmp_path / "xdg" / "usvjax" / cache.version_tag()
    # an explicit JAX folder (the test suite's) is used as it is
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "jax"))
    assert cache._folder() == tmp_path / "jax"
    # USVJAX_CACHE_DIR wins over both; empty, it switches the cache off
    monkeypatch.setenv("USVJAX_CACHE_DIR", str(tmp_path / "mine"))
    assert cache._folder() == tmp_path / "mine" / cache.version_tag()
    monkeypatch.setenv("USVJAX_CACHE_DIR", "")
    assert cache.cache_root() is None and cache._folder() is None
    assert cache.enable_compilation_cache() is None


def test_version_tag_names_both_versions():
    import jax
    import jaxlib

    tag = cache.version_tag()
    assert jax.__version__ in tag and jaxlib.__version__ in tag and tag.startswith("jax-")


def test_cache_info_and_clear(cache_env, capsys):
    current = cache_env / cache.version_tag()
    stale = cache_env / "jax-0.0.1-jaxlib-0.0.1"
    for folder, n in ((current, 3), (stale, 2)):
        folder.mkdir(parents=True)
        for i in range(n):
            (folder / f"entry{i}").write_bytes(b"x" * 10)
    assert main(["cache", "info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["folder"] == str(current) and info["enabled"]
    assert info["versions"][cache.version_tag()] == {"entries": 3, "bytes": 30, "stale": False}
    assert info["versions"][stale.name]["stale"]
    assert main(["cache", "clear", "--stale", "--json"]) == 0
    cleared = json.loads(capsys.readouterr().out)
    assert cleared["removed"] == 2 and not stale.exists() and current.exists()
    assert main(["cache", "clear"]) == 0
    assert "removed 3 entries" in capsys.readouterr().out and not current.exists()


def test_cache_stale_needs_clear(cache_env, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["cache", "info", "--stale"])
    assert exc.value.code == 2
    assert "--stale goes with clear" in capsys.readouterr().err


def test_cache_off_is_reported(monkeypatch, capsys):
    monkeypatch.setenv("USVJAX_CACHE_DIR", "")
    assert main(["cache", "info"]) == 0
    assert "off" in capsys.readouterr().out


_RUN = ["reproduce", "--controllers", "C4", "--t-final", "0.2", "--dt", "2e-3", "--mode",
        "sampled", "--no-figures", "--json"]  # fmt: skip


def _cli(env, *extra):
    proc = subprocess.run([sys.executable, "-m", "usvjax", *_RUN, *extra], env=env,
                          capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(proc.stdout)


def _entries(folder):
    return sum(1 for p in folder.rglob("*") if p.is_file()) if folder.exists() else 0


def test_the_gpu_autotuning_cache_stays_off_without_a_gpu_plugin(monkeypatch):
    monkeypatch.delenv("JAX_PERSISTENT_CACHE_ENABLE_XLA_CACHES", raising=False)
    monkeypatch.setitem(sys.modules, "jax_plugins", None)  # importing it fails
    assert cache.xla_caches() == "none"
    monkeypatch.setenv("JAX_PERSISTENT_CACHE_ENABLE_XLA_CACHES", "all")
    assert cache.xla_caches() == "all"  # the user's choice stands


@pytest.mark.slow  # four CLI processes, two of them compiling every program cold
def test_cli_cold_and_warm_equal_bitwise(tmp_path):
    # the CLI's own settings, not the ones conftest.py exports
    suite = ("JAX_COMPILATION_CACHE_DIR", "JAX_PERSISTENT_CACHE_ENABLE_XLA_CACHES")
    env = {k: v for k, v in os.environ.items() if k not in suite}
    env["USVJAX_CACHE_DIR"] = str(tmp_path / "c")
    folder = tmp_path / "c" / cache.version_tag()
    off = _cli(env | {"USVJAX_CACHE_DIR": ""}, "--out", str(tmp_path / "off"))
    assert _entries(tmp_path / "c") == 0  # switched off: nothing written
    cold = _cli(env, "--out", str(tmp_path / "cold"))
    written = _entries(folder)
    assert written > 0
    warm = _cli(env, "--out", str(tmp_path / "warm"))
    assert _entries(folder) == written  # every program came from the cache
    # a copy in another folder is read too: its path is not in the keys (xla_caches)
    shutil.copytree(tmp_path / "c", tmp_path / "moved")
    moved = _cli(env | {"USVJAX_CACHE_DIR": str(tmp_path / "moved")},
                 "--out", str(tmp_path / "moved_out"))  # fmt: skip
    assert _entries(tmp_path / "moved" / cache.version_tag()) == written
    # json floats round-trip exactly: equal JSON is equal bits
    assert off == cold == warm == moved
