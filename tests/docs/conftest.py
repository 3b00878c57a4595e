"""The quick documentation build, made once per test session and read by every docs test.

Under pytest-xdist the workers share one build: the first worker to need it builds it in the
session's common temporary folder, under a file lock, and the others wait for it and read it.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from filelock import FileLock

from tests.docs.site import build


@pytest.fixture(scope="session")
def docs_html(tmp_path_factory, worker_id):
    """The HTML folder of one quick build of the site (``sphinx-build -W``, gallery included)."""
    if worker_id == "master":   # not distributed: this process is the only one
        html, _ = build(tmp_path_factory.mktemp("docs-site"), quick=True)
        return html
    shared = tmp_path_factory.getbasetemp().parent
    with FileLock(str(shared / "docs-site.lock")):
        done, failed = shared / "docs-site.built", shared / "docs-site.failed"
        if failed.is_file():   # another worker's build failed: the same failure, not a second build
            pytest.fail(failed.read_text(), pytrace=False)
        if done.is_file():
            return Path(done.read_text())
        site = shared / "docs-site"
        site.mkdir()
        try:
            html, _ = build(site, quick=True)
        except AssertionError as error:
            failed.write_text(str(error))
            raise
        done.write_text(str(html))
    return html
