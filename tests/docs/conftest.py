"""The quick documentation build, made once per test session and read by every docs test."""

from __future__ import annotations

import pytest

from tests.docs.site import build


@pytest.fixture(scope="session")
def docs_html(tmp_path_factory):
    """The HTML folder of one quick build of the site (``sphinx-build -W``, gallery included)."""
    html, _ = build(tmp_path_factory.mktemp("docs-site"), quick=True)
    return html
