"""The documentation builds with warnings as errors, gallery included, and holds what it promises.

The quick build (``tests/docs/site.py``: ``sphinx-build -W`` on a copy of ``docs/``, every gallery
example in its short version) is made once per session by the ``docs_html`` fixture and shared
by every docs test. The slow test builds the full gallery.

What is checked on the result, beyond the exit status:

* every page and every module page of the API reference exists;
* every gallery example ran: its page, at least one figure, its printed output, and its
  downloadable script and notebook;
* the command-line reference documents every option of every sub-command of
  :func:`workbench.cli.build_parser` (it is generated from it; this checks it was);
* every section label that the code's references are mapped to exists in the inventory;
* the pages carry their equations for MathJax.
"""

from __future__ import annotations

import argparse
import re
import zlib
from pathlib import Path

import pytest

from tests.docs.site import DOCS, build

PAGES = ("index", "model", "controller", "baselines", "lmi", "report", "flight_computer", "cli", "adding_controller",
         "api/index", "auto_examples/index")
PACKAGES = ("safeio", "nonlinear", "lpv", "hmv", "analysis", "workbench")
#: modules whose API page must exist (a sample from every package, the registry and the CLI)
MODULES = ("safeio.errors", "nonlinear.plant", "nonlinear.controllers.base", "lpv.synthesis.lmi", "hmv.registry",
           "analysis.metrics", "workbench.cli")
EXAMPLES = tuple(sorted(p.stem for p in (DOCS / "examples").glob("plot_*.py")))
#: the labels that the references of the code are mapped to (the docs pages' stable anchors)
LABELS = ("model", "model-states", "model-equations", "model-restoration", "model-wings", "model-cg-shift",
          "model-flight-condition", "model-aero", "model-aero-fits", "model-aero-scale", "model-sweep-aero",
          "model-surfaces", "model-actuators", "model-disturbance", "model-mismatch", "model-scenario",
          "model-integration", "model-reconstructions",
          "controller", "controller-parameters", "controller-error-system", "controller-surface",
          "controller-fix-exponent", "controller-lemma1", "controller-law", "controller-adaptation",
          "controller-adp", "controller-units", "controller-properties", "controller-corrections",
          "baselines", "baselines-rule", "baselines-ref9", "baselines-ref9-linearisation",
          "baselines-ref9-synthesis", "baselines-ref9-switching", "baselines-ref9-verification",
          "baselines-ref13", "baselines-lqr", "baselines-tuning",
          "lmi", "lmi-design-model", "lmi-families", "lmi-objectives", "lmi-scaling", "lmi-certification",
          "lmi-guarantees", "lmi-strict", "lmi-verification",
          "report", "report-outputs", "report-metrics", "report-claims", "report-studies", "report-rules",
          "report-fair", "report-measurements", "report-scenarios", "report-causes",
          "cli", "cli-errors", "cli-configuration", "cli-workbench", "cli-report",
          "adding-controller", "adding-controller-interface", "adding-controller-example",
          "adding-controller-register", "adding-controller-checklist", "api", "gallery")


def check_gallery(html: Path) -> None:
    downloads = {p.name for p in (html / "_downloads").rglob("*") if p.is_file()}
    images = {p.name for p in (html / "_images").glob("*.png")}
    assert len(EXAMPLES) >= 6, EXAMPLES
    for example in EXAMPLES:
        page = html / "auto_examples" / f"{example}.html"
        assert page.is_file(), f"no page for {example}"
        text = page.read_text(encoding="utf-8")
        assert "sphx-glr-script-out" in text, f"{example}: no printed output on its page"
        assert any(name.startswith(f"sphx_glr_{example}_") for name in images), f"{example}: no figure"
        assert f"{example}.py" in downloads, f"{example}: no downloadable script"
        assert f"{example}.ipynb" in downloads, f"{example}: no downloadable notebook"


def _options(parser: argparse.ArgumentParser):
    """(sub-command path, option string) of every option of ``parser`` and its sub-parsers."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                for path, option in _options(sub):
                    yield (name,) + path, option
        elif not isinstance(action, argparse._HelpAction):  # the reference leaves out -h/--help
            for option in action.option_strings:
                yield (), option


def check_cli_reference(html: Path) -> None:
    from workbench.cli import build_parser

    text = html.joinpath("cli.html").read_text(encoding="utf-8")
    options = list(_options(build_parser()))
    assert len(options) > 20, "the option walk found too few options: the walk itself is wrong"
    missing = [f"{' '.join(path)} {option}" for path, option in options if option not in text]
    assert not missing, f"options missing from the command-line reference: {missing}"
    for path, _ in options:
        for name in path:
            assert f">{name}<" in text or f"{name}</" in text, f"sub-command {name} missing"


def check_labels(html: Path) -> None:
    from sphinx.util.inventory import InventoryFile

    with open(html / "objects.inv", "rb") as f:
        inventory = InventoryFile.load(f, "", lambda base, uri: uri)
    labels = set(inventory.get("std:label", {}) if isinstance(inventory, dict) else inventory.data["std:label"])
    missing = [label for label in LABELS if label not in labels]
    assert not missing, f"labels missing: {missing}"


def check_pages(html: Path) -> None:
    for page in PAGES:
        assert (html / f"{page}.html").is_file(), f"page {page} missing"
    for module in PACKAGES + MODULES:
        assert (html / "api" / "generated" / f"{module}.html").is_file(), f"API page of {module} missing"
    model = html.joinpath("model.html").read_text(encoding="utf-8")
    assert "mathjax" in model.lower() and r"\Omega" in model
    # a docstring's plain-text formula reached the API page as written, not as a substitution
    sliding = html.joinpath("api", "generated", "nonlinear.sliding.html").read_text(encoding="utf-8")
    assert "|e|" in sliding


def test_every_page_and_api_module_page_exists(docs_html):
    check_pages(docs_html)


def test_every_gallery_example_ran(docs_html):
    check_gallery(docs_html)


def test_the_cli_reference_has_every_option(docs_html):
    check_cli_reference(docs_html)


def test_every_mapped_label_exists(docs_html):
    check_labels(docs_html)


@pytest.mark.slow
def test_docs_build_full_gallery(tmp_path):
    html, _ = build(tmp_path, quick=False)
    check_pages(html)
    check_gallery(html)


def test_label_check_detects_a_missing_label(tmp_path):
    """The label check is trusted only because it fails on an inventory without the label."""
    from sphinx.util.inventory import InventoryFile  # noqa: F401  (the check's own reader)

    inv = tmp_path / "objects.inv"
    body = zlib.compress(b"model std:label -1 model.html#$ The vehicle model\n")
    inv.write_bytes(b"# Sphinx inventory version 2\n# Project: x\n# Version: 0\n"
                    b"# The remainder of this file is compressed using zlib.\n" + body)
    with pytest.raises(AssertionError, match="labels missing"):
        check_labels(tmp_path)


def test_example_list_matches_the_gallery_folder():
    """Each example reads the quick setting, so that the test build stays short."""
    for example in EXAMPLES:
        text = (DOCS / "examples" / f"{example}.py").read_text(encoding="utf-8")
        assert re.search(r'os\.environ\.get\("HMV_DOCS_QUICK"', text), f"{example} ignores HMV_DOCS_QUICK"
