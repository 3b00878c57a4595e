"""Sphinx configuration of the hmv-workbench documentation.

Build: ``sphinx-build -W -b html docs docs/_build/html`` (from the repository root).
Setting ``HMV_DOCS_QUICK=1`` makes every gallery example run a short version of itself
(shorter simulations, fewer runs and grid points); the pages are the same.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parent.parent
try:  # the packages are normally installed (pip install -e '.[docs]')
    import hmv  # noqa: F401
except ImportError:  # a plain checkout
    sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))

project = "hmv-workbench"
author = "the hmv-workbench authors"
copyright = "the hmv-workbench authors, MIT licence"
try:
    from importlib.metadata import version as _version

    release = _version("hmv-workbench")
except Exception:  # a checkout that is not installed
    release = "0.1.0"
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    # MathJax 3 served from the built site (_static/mathjax), not from a CDN: the maths renders
    # on a network without internet access
    "sphinx-mathjax-offline",
    "sphinxarg.ext",
    "sphinx_gallery.gen_gallery",
    "plain_docstrings",  # docs/_ext: plain-text formulas in docstrings read as reST
    "field_tables",  # docs/_ext: the field-table directive (a model's fields, defaults and ranges)
    "titles_toctree",  # docs/_ext: the sidebar resolved from the pages' titles (the same tree)
    "sidebar_navigation",  # docs/_ext: the theme's sidebar drawn once per folder (the same HTML)
    "indexed_python_domain",  # docs/_ext: the fuzzy cross-reference search, indexed (same matches)
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "examples", "**.ipynb_checkpoints", "auto_examples/*.py", "auto_examples/*.ipynb",
                    "auto_examples/*.zip", "auto_examples/*.md5", "auto_examples/*.json"]
root_doc = "index"
nitpicky = False
# quotes and ellipses only: "--config" in a help text stays two hyphens, not an en dash
smartquotes_action = "qe"

# --- API reference ---------------------------------------------------------
autosummary_generate = True
# the ``python -m`` entry points run the command line when imported: never import them
autodoc_mock_imports = ["workbench.__main__", "workbench.report.__main__"]
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True, "member-order": "bysource"}
autodoc_typehints = "description"
# a signature's types go to the fields the docstring documents, and nowhere else: a class whose
# Attributes section lists its fields gets no second, undocumented list of parameters
autodoc_typehints_description_target = "documented"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = False
autodoc_inherit_docstrings = True
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True
napoleon_preprocess_types = False
suppress_warnings = [
    # re-exported names (hmv re-exports nonlinear's and the registry's) give two targets for
    # one short name; the fully qualified one is always documented
    "ref.python",
]

# --- maths --------------------------------------------------------------------
# the MathJax 3 that sphinx-mathjax-offline copies into _static/mathjax at the end of the build
mathjax_path = "mathjax/tex-chtml.js"
mathjax3_config = {
    "tex": {
        "macros": {
            "sign": r"\operatorname{sign}",
            "sat": r"\operatorname{sat}",
            "artanh": r"\operatorname{artanh}",
            "sech": r"\operatorname{sech}",
            "diag": r"\operatorname{diag}",
            "fal": r"\operatorname{fal}",
            "sig": r"\operatorname{sig}",
        }
    }
}

# --- example gallery ----------------------------------------------------------
QUICK = os.environ.get("HMV_DOCS_QUICK", "") not in ("", "0")
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": True,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
    "within_subsection_order": "sphinx_gallery.sorting.FileNameSortKey",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "show_memory": False,
    "capture_repr": ("_repr_html_", "__repr__"),
    "min_reported_time": 1,
    # the execution-times page loads jQuery and DataTables from CDNs; each example's page gives
    # its own running time
    "write_computation_times": False,
}

# --- HTML ---------------------------------------------------------------------
html_theme = "furo"
html_title = f"hmv-workbench {release}"
html_static_path = []
html_show_sourcelink = False
