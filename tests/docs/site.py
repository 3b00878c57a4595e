"""Building the documentation site for the docs tests, and reading what the built pages load.

:func:`build` runs ``sphinx-build -W`` on a copy of ``docs/`` in a temporary folder (so that a
stale gallery or API stub in the work tree cannot stand in for a fresh one). The quick build
(``HMV_DOCS_QUICK=1``: every gallery example runs its short version) is made once per test
session by the ``docs_html`` fixture of ``tests/docs/conftest.py`` and read by every docs test.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def extension(name: str):
    """The module of the docs' own Sphinx extension ``docs/_ext/<name>.py`` (not a package)."""
    spec = importlib.util.spec_from_file_location(f"docs_ext_{name}", DOCS / "_ext" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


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


#: an attribute that makes the browser fetch something when the page loads: a script's or a
#: frame's ``src``, a stylesheet's or a preloaded resource's ``href``, a CSS ``@import`` or ``url()``
_TAG = re.compile(r"<(script|link|iframe|img|source|embed)\b([^>]*)>", re.IGNORECASE)
_ATTR = re.compile(r"""\b(src|href)\s*=\s*["']([^"']*)["']""", re.IGNORECASE)
_REL = re.compile(r"""\brel\s*=\s*["']([^"']*)["']""", re.IGNORECASE)
_CSS_URL = re.compile(r"""(?:@import\s+|url\(\s*)["']?((?:https?:)?//[^"')\s]+)""", re.IGNORECASE)
_EXTERNAL = re.compile(r"^(?:https?:)?//", re.IGNORECASE)
#: link relations that the browser does not fetch at load (a plain hyperlink has no rel at all)
_PASSIVE_REL = {"canonical", "author", "license", "search", "index", "next", "prev", "help",
                "alternate", "bookmark"}


def external_loads(text: str) -> list[str]:
    """Every URL on another host that a page or stylesheet ``text`` loads by itself.

    Hyperlinks (``<a href>``) are not loads: a reader follows them or not.
    """
    found = []
    for tag, attrs in _TAG.findall(text):
        for name, url in _ATTR.findall(attrs):
            if not _EXTERNAL.match(url):
                continue
            if tag.lower() == "link":
                rel = _REL.search(attrs)
                rels = set((rel.group(1) if rel else "").lower().split())
                if rels and rels <= _PASSIVE_REL:
                    continue
            found.append(f"<{tag.lower()} {name}={url}>")
    found += [f"css {url}" for url in _CSS_URL.findall(text)]
    return found


def site_external_loads(html: Path) -> dict[str, list[str]]:
    """``{page: external loads}`` of every HTML page and stylesheet of the built site."""
    out = {}
    for path in sorted(html.rglob("*")):
        if path.suffix in (".html", ".css") and path.is_file():
            hits = external_loads(path.read_text(encoding="utf-8", errors="replace"))
            if hits:
                out[str(path.relative_to(html))] = hits
    return out
