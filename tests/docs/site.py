"""Building the documentation site for the docs tests.

:func:`build` runs ``sphinx-build -W`` on a copy of ``docs/`` in a temporary folder (so that a
stale gallery or API stub in the work tree cannot stand in for a fresh one). The quick build
(``HMV_DOCS_QUICK=1``: every gallery example runs its short version) is made once per test
session by the ``docs_html`` fixture of ``tests/docs/conftest.py`` and read by every docs test.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def build(tmp: Path, *, quick: bool) -> tuple[Path, float]:
    """Copy ``docs/`` to ``tmp`` and build it there; the HTML folder and the build's wall time [s]."""
    source = tmp / "docs"
    shutil.copytree(DOCS, source, ignore=shutil.ignore_patterns(
        "_build", "auto_examples", "generated", "sg_execution_times.rst", "__pycache__"))
    # the tutorial includes a source file of the package by a path relative to docs/; the build
    # runs in the repository (cwd=ROOT), so the packages are imported from there, never through
    # this link (whose path changes every run and would miss the compile cache)
    (tmp / "nonlinear").symlink_to(ROOT / "nonlinear", target_is_directory=True)
    env = dict(os.environ, MPLBACKEND="Agg")
    if quick:
        env["HMV_DOCS_QUICK"] = "1"
    else:
        env.pop("HMV_DOCS_QUICK", None)
    html = tmp / "html"
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           "-d", str(tmp / "doctrees"), str(source), str(html)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=1800)
    elapsed = time.perf_counter() - start
    assert proc.returncode == 0, f"sphinx-build -W failed ({proc.returncode}):\n{proc.stderr[-6000:]}"
    print(f"docs build ({'quick' if quick else 'full'} gallery): {elapsed:.1f} s")
    return html, elapsed
