"""pyflakes and ruff (its default rules and E501, its format) find nothing in the packages.

ruff checks with the configuration of pyproject.toml: its default rules and E501, lines longer than
its ``line-length`` of 100 characters (comments, docstrings and strings included, which the
formatter does not wrap). Each checker is first shown to report an undefined name and an unused
import in a small file, and ruff a line of 101 characters but not one of 100, so that an empty
report means a clean package and not a checker that did not run.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("safeio", "nonlinear", "lpv", "hmv", "analysis", "workbench")
#: lines 6 and 7 are comments of 100 and 101 characters
FLAWED = (
    "import os\n\n\ndef f():\n    return undefined_name\n"
    + ("#" + " y" * 49 + "y\n")
    + ("#" + " y" * 50 + "\n")
)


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
    assert [len(line) for line in FLAWED.splitlines()[-2:]] == [100, 101]
    out = ruff(flawed)
    assert out.returncode == 1
    assert "F401" in out.stdout and "F821" in out.stdout
    # E501 on line 7 only: the 101-character line, not the 100-character one
    assert out.stdout.count("E501") == 1 and "E501 Line too long (101 > 100)" in out.stdout
    assert "flawed.py:7:101" in out.stdout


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
