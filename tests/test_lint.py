"""pyflakes and ruff (its default rules, its format) find nothing in the packages.

Each checker is first shown to report an undefined name and an unused import in a small file,
so that an empty report means a clean package and not a checker that did not run.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("safeio", "nonlinear", "lpv", "hmv", "analysis", "workbench")
FLAWED = "import os\n\n\ndef f():\n    return undefined_name\n"


def pyflakes(*paths) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "pyflakes", *map(str, paths)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )


def test_pyflakes_reports_a_flawed_file(tmp_path):
    flawed = tmp_path / "flawed.py"
    flawed.write_text(FLAWED)
    out = pyflakes(flawed)
    assert out.returncode == 1
    assert (
        "'os' imported but unused" in out.stdout and "undefined name 'undefined_name'" in out.stdout
    )


def test_pyflakes_finds_nothing_in_the_packages():
    out = pyflakes(*PACKAGES)
    assert (out.returncode, out.stdout + out.stderr) == (0, "")


def ruff(*paths) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "ruff",
            "check",
            "--no-cache",
            "--quiet",
            "--config",
            str(ROOT / "pyproject.toml"),
            *map(str, paths),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )


def test_ruff_reports_a_flawed_file(tmp_path):
    flawed = tmp_path / "flawed.py"
    flawed.write_text(FLAWED)
    out = ruff(flawed)
    assert out.returncode == 1
    assert "F401" in out.stdout and "F821" in out.stdout


def test_ruff_finds_nothing_in_the_packages():
    out = ruff(*PACKAGES)
    assert (out.returncode, out.stdout + out.stderr) == (0, "")


def ruff_format_check(*paths) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "ruff",
            "format",
            "--check",
            "--no-cache",
            "--config",
            str(ROOT / "pyproject.toml"),
            *map(str, paths),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )


def test_ruff_format_reports_a_misformatted_file(tmp_path):
    misformatted = tmp_path / "misformatted.py"
    misformatted.write_text("x = [1,2,\n  3]\n")
    out = ruff_format_check(misformatted)
    assert out.returncode == 1 and "misformatted.py" in out.stdout


def test_the_packages_are_as_ruff_formats_them():
    out = ruff_format_check(*PACKAGES)
    assert out.returncode == 0, out.stdout + out.stderr
