"""The sidebar resolved from the cut tables of contents is the one Sphinx resolves from the whole.

``docs/_ext/titles_toctree.py`` cuts each page's table of contents to what the titles-only
toctree keeps, once per build, and the theme's sidebar is resolved from the cut tables. Here
Sphinx's own resolution of a titles-only toctree entry is run on both tables, the whole and the
cut, of every page of the session's quick build (``docs_html``), and must give the same tree.
The comparison is first shown to tell a cut that loses a toctree nested in a section from the
right cut.
"""

from __future__ import annotations

import pickle
from types import SimpleNamespace

from docutils import nodes
from sphinx import addnodes
from sphinx.environment.adapters.toctree import _entries_from_toctree
from sphinx.util.matching import Matcher
from sphinx.util.tags import Tags

from tests.docs.site import extension

_EXTENSION = extension("titles_toctree")
cuttable = _EXTENSION.cuttable
titles_only_toc = _EXTENSION.titles_only_toc


def resolved(env, tocs: dict, docname: str, ancestors: frozenset = frozenset()) -> str:
    """Sphinx's titles-only, uncollapsed resolution of a toctree entry for ``docname`` (with
    its sub-toctrees) read from ``tocs``, as text."""
    toctree = addnodes.toctree(entries=[(None, docname)], parent="index")
    whole, env.tocs = env.tocs, tocs
    try:
        (tree,) = _entries_from_toctree(
            env, True, True, False, True, Tags(), ancestors, Matcher([]), Matcher([]), toctree, []
        )
    finally:
        env.tocs = whole
    return tree.pformat()


def _entry(title: str, ref: str, anchor: str = "", *children) -> nodes.list_item:
    link = nodes.reference("", title, internal=True, refuri=ref, anchorname=anchor)
    return nodes.list_item("", addnodes.compact_paragraph("", "", link), *children)


def test_the_comparison_tells_a_cut_that_loses_a_nested_toctree():
    # a page whose second section holds a toctree of a child page
    nested = addnodes.toctree(entries=[(None, "child")])
    page = nodes.bullet_list(
        "",
        _entry(
            "Page",
            "page",
            "",
            nodes.bullet_list(
                "",
                _entry("One", "page", "#one"),
                _entry("Two", "page", "#two", nodes.bullet_list("", nested)),
            ),
        ),
    )
    child = nodes.bullet_list(
        "", _entry("Child", "child", "", nodes.bullet_list("", _entry("Part", "child", "#part")))
    )
    env = SimpleNamespace(
        tocs={"page": page, "child": child}, titles={}, metadata={"page": {}, "child": {}}
    )
    right = {"page": titles_only_toc(page), "child": titles_only_toc(child)}
    wrong = {"page": nodes.bullet_list("", _entry("Page", "page")), "child": right["child"]}
    sidebar = resolved(env, env.tocs, "page")
    assert "Child" in sidebar and "Two" not in sidebar
    assert resolved(env, right, "page") == sidebar
    assert resolved(env, wrong, "page") != sidebar


def test_every_page_resolves_to_the_same_sidebar_from_its_cut_table(docs_html):
    with open(docs_html.parent / "doctrees" / "environment.pickle", "rb") as f:
        env = pickle.load(f)
    assert len(env.tocs) > 100 and all(cuttable(env, name) for name in env.tocs)
    cut = {name: titles_only_toc(toc) for name, toc in env.tocs.items()}
    # the API pages' tables list every documented object: the cut must drop most of the tree
    sizes = [sum(1 for _ in tocs[name].findall()) for tocs in (env.tocs, cut) for name in env.tocs]
    assert sum(sizes[len(env.tocs) :]) * 3 < sum(sizes[: len(env.tocs)])
    differ = [
        name for name in env.tocs if resolved(env, cut, name) != resolved(env, env.tocs, name)
    ]
    assert differ == []
    # a page on the path to the current page is deep-copied rather than cut by depth
    path = frozenset({"index", "api/index"})
    assert resolved(env, cut, "api/index", path) == resolved(env, env.tocs, "api/index", path)
