"""The built site works offline: no page loads anything from another host.

Read from the one quick build of the session (``docs_html``, ``tests/docs/conftest.py``). No page
or stylesheet loads a script, a stylesheet, a font or a frame from another host: the maths is
typeset by a MathJax that the site serves from ``_static/`` (sphinx-mathjax-offline), and the
gallery writes no execution-times page (it loaded jQuery and DataTables from CDNs). The finder
is first shown to find planted external loads and to leave hyperlinks alone.
"""

from __future__ import annotations

import re

from tests.docs.site import external_loads, site_external_loads


def test_the_load_finder_finds_planted_external_loads_and_no_hyperlink():
    page = ('<script src="https://cdn.example.org/x.js"></script>'
            '<script src="_static/a.js"></script>'
            '<link rel="stylesheet" href="//cdn.example.org/s.css">'
            '<link rel="canonical" href="https://x">'
            '<a href="https://example.org/paper">paper</a>'
            '<style>@import url("https://f.example/f.css");</style>')
    assert external_loads(page) == ["<script src=https://cdn.example.org/x.js>",
                                    "<link href=//cdn.example.org/s.css>",
                                    "css https://f.example/f.css"]


def test_no_page_loads_anything_from_another_host(docs_html):
    assert site_external_loads(docs_html) == {}


def test_the_maths_is_typeset_by_a_mathjax_the_site_serves(docs_html):
    model = (docs_html / "model.html").read_text(encoding="utf-8")
    scripts = re.findall(r'<script[^>]*src="([^"]*mathjax[^"]*)"', model, re.IGNORECASE)
    assert scripts, "model.html loads no MathJax"
    for src in scripts:
        path = (docs_html / src.split("?")[0]).resolve()
        assert path.is_file() and path.stat().st_size > 100_000, f"{src} is not served by the site"
    assert (docs_html / "_static" / "mathjax" / "output" / "chtml" / "fonts").is_dir()
    assert not list(docs_html.rglob("sg_execution_times.html"))
