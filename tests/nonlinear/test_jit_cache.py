"""The compiled-code cache: a corrupt entry is rebuilt, an unwritable folder means no cache.

Each case runs a small module with one compiled function in a fresh process, with its own
HMV_CACHE_DIR, as a user's command would: first to fill the cache, then after damaging it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from nonlinear._jit import cache_base

ROOT = Path(__file__).resolve().parents[2]
MODULE = """
import warnings
warnings.simplefilter("always")
from nonlinear._jit import jit

@jit
def add_one(x):
    return x + 1.0

print(add_one(2.0))
"""


def run(folder: Path, cache) -> subprocess.CompletedProcess:
    env = {**os.environ, "HMV_CACHE_DIR": str(cache), "PYTHONPATH": f"{folder}{os.pathsep}{ROOT}"}
    return subprocess.run([sys.executable, "-c", "import probe_module"], cwd=folder, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.fixture()
def probe(tmp_path):
    folder = tmp_path / "code"
    folder.mkdir()
    (folder / "probe_module.py").write_text(MODULE)
    return folder


def cache_files(cache: Path, suffix: str) -> list[Path]:
    return sorted(cache.rglob(f"*probe_module*{suffix}"))


@pytest.mark.parametrize("damage", ["truncate", "garbage"])
@pytest.mark.parametrize("suffix", [".nbi", ".nbc"])
def test_a_corrupt_entry_is_deleted_and_compiled_again(probe, tmp_path, damage, suffix):
    cache = tmp_path / "cache"
    first = run(probe, cache)
    assert first.returncode == 0 and first.stdout == "3.0\n", first.stderr
    (entry,) = cache_files(cache, suffix)
    data = entry.read_bytes()
    entry.write_bytes(data[: len(data) // 2] if damage == "truncate" else b"\x80\x04garbage" * 7)
    damaged = run(probe, cache)
    assert damaged.returncode == 0 and damaged.stdout == "3.0\n", damaged.stderr
    warnings_shown = [line for line in damaged.stderr.splitlines() if "CacheWarning" in line]
    assert len(warnings_shown) == 1 and "unloadable compiled-code cache entry" in warnings_shown[0]
    assert "Traceback" not in damaged.stderr
    again = run(probe, cache)   # rebuilt: loads cleanly
    assert again.returncode == 0 and "CacheWarning" not in again.stderr


def test_an_unwritable_cache_folder_means_running_uncached(probe, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    result = run(probe, blocker / "cache")
    assert result.returncode == 0 and result.stdout == "3.0\n", result.stderr
    assert "cannot be written" in result.stderr and "running without it" in result.stderr
    assert not list(probe.rglob("*.nbi")) and not list(probe.rglob("*.nbc"))   # nothing in the source tree


def test_an_empty_cache_variable_means_the_default(monkeypatch):
    monkeypatch.setenv("HMV_CACHE_DIR", "")
    assert cache_base() == Path.home() / ".cache" / "hmv-workbench"
    monkeypatch.setenv("HMV_CACHE_DIR", "/tmp/somewhere")
    assert cache_base() == Path("/tmp/somewhere")


#: three compiled functions whose saves all fail as on a full disk (ENOSPC at the write)
FULL_DISK_MODULE = """
import errno
import warnings
warnings.simplefilter("always")
from numba.core import caching
from nonlinear._jit import jit

def full(self, name, data):
    raise OSError(errno.ENOSPC, "No space left on device")

caching.IndexDataCacheFile._save_data = full

@jit
def one(x):
    return x + 1.0

@jit
def two(x):
    return x + 2.0

@jit
def three(x):
    return x + 3.0

print(one(0.0), two(0.0), three(0.0))
"""


def test_a_full_disk_gives_one_warning_per_process(tmp_path):
    folder = tmp_path / "code"
    folder.mkdir()
    (folder / "probe_module.py").write_text(FULL_DISK_MODULE)
    result = run(folder, tmp_path / "cache")
    assert result.returncode == 0 and result.stdout == "1.0 2.0 3.0\n", result.stderr
    shown = [line for line in result.stderr.splitlines() if "CacheWarning" in line]
    assert len(shown) == 1 and "No space left on device" in shown[0], result.stderr


@pytest.mark.parametrize("suffix", [".nbi", ".nbc"])
def test_a_cache_entry_that_is_a_pipe_is_a_miss_and_never_blocks(probe, tmp_path, suffix):
    """A FIFO where the index (or data) file was: opening it for reading would block for ever."""
    cache = tmp_path / "cache"
    assert run(probe, cache).returncode == 0
    (entry,) = cache_files(cache, suffix)
    entry.unlink()
    os.mkfifo(entry)
    result = run(probe, cache)   # the subprocess timeout turns a hang into a failure
    assert result.returncode == 0 and result.stdout == "3.0\n", result.stderr
    shown = [line for line in result.stderr.splitlines() if "CacheWarning" in line]
    assert len(shown) == 1 and "not a regular file" in shown[0], result.stderr
    if suffix == ".nbi":   # the index is left as it is; a data file is replaced by the new entry
        assert entry.is_fifo()
    else:
        assert entry.is_file()


PROBE_SOURCE = """
from nonlinear.sliding import alpha
alpha(0.1, 2.0, 0.6)
print(sum(alpha.stats.cache_hits.values()), sum(alpha.stats.cache_misses.values()))
"""


def _copy_of_the_sources(folder: Path) -> Path:
    for package in ("nonlinear", "safeio"):
        shutil.copytree(ROOT / package, folder / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    return folder


def _hits_and_misses(folder: Path, cache: Path) -> tuple[int, int]:
    env = {**os.environ, "HMV_CACHE_DIR": str(cache), "PYTHONPATH": str(folder)}
    proc = subprocess.run([sys.executable, "-c", PROBE_SOURCE], cwd=folder, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    hits, misses = proc.stdout.split()
    return int(hits), int(misses)


def test_a_copy_of_the_same_sources_elsewhere_reuses_the_compiled_code(tmp_path):
    """The cache is keyed on the sources' content, not their place or modification time: a
    second copy of the package in another folder, its files newer, loads what the first one
    compiled. The control: an edit to a compiled source in the copy compiles again."""
    cache = tmp_path / "cache"
    first = _copy_of_the_sources(tmp_path / "first")
    assert _hits_and_misses(first, cache) == (0, 1)  # an empty cache: compiled
    second = _copy_of_the_sources(tmp_path / "second")
    os.utime(second / "nonlinear" / "sliding.py")  # newer than the file compiled
    assert _hits_and_misses(second, cache) == (1, 0)
    with open(second / "nonlinear" / "sliding.py", "a", encoding="utf-8") as edited:
        edited.write("\n# an edit\n")
    assert _hits_and_misses(second, cache) == (0, 1)
