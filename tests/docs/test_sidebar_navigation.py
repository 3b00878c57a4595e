"""Every page's sidebar drawn from its folder's tree is the one the theme draws for the page.

``docs/_ext/sidebar_navigation.py`` resolves and rewrites the sidebar's tree once per folder and
marks each page's branch in the HTML. Here a Sphinx application is opened on the session's quick
build (``docs_html``: its sources, its environment) and, for every page the build wrote, the
theme's own computation, ``get_navigation_tree(toctree(...))`` with the page's ``toctree`` as the
build has it, is compared with the folder's tree marked for that page, and found in the page the
build wrote. The comparison is first shown to tell one page's marks from another's. The cases
that leave the sidebar to the theme are then shown to do so.
"""

from __future__ import annotations

import io
from types import SimpleNamespace

import furo
import pytest
from furo.navigation import get_navigation_tree
from sphinx import addnodes
from sphinx.application import Sphinx
from sphinx.builders.dirhtml import DirectoryHTMLBuilder

from tests.docs.site import extension

_NAVIGATION = extension("sidebar_navigation")
_TITLES = extension("titles_toctree")
SIDEBAR = _NAVIGATION.SIDEBAR


@pytest.fixture(scope="module")
def site(docs_html, tmp_path_factory):
    """A Sphinx application opened (never built) on the session build's sources and environment.

    The environment is kept only where it was made (Sphinx drops it for a moved source folder).
    The API stubs are there already, so they are not generated again; the HTML goes elsewhere.
    """
    build = docs_html.parent
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("HMV_DOCS_QUICK", "1")
        patch.setenv("MPLBACKEND", "Agg")
        app = Sphinx(
            str(build / "docs"),
            str(build / "docs"),
            str(tmp_path_factory.mktemp("sidebar-navigation")),
            str(build / "doctrees"),
            "html",
            status=None,
            warning=io.StringIO(),
            confoverrides={"autosummary_generate": False},
        )
    assert len(app.env.tocs) > 150  # the build's environment, not a fresh one
    pages = sorted(
        str(p.relative_to(docs_html).with_suffix(""))
        for p in docs_html.rglob("*.html")
        if not p.relative_to(docs_html).parts[0].startswith("_")
    )
    return SimpleNamespace(app=app, builder=app.builder, html=docs_html, pages=pages)


def page_toctree(builder, pagename: str, tocs):
    """The ``toctree`` of ``pagename``'s page context as the build has it (``titles_toctree``)."""
    context = {"toctree": lambda **kwargs: builder._get_local_toctree(pagename, **kwargs)}
    _TITLES._sidebar_toctree(tocs)(
        SimpleNamespace(builder=builder), pagename, "page.html", context, None
    )
    return context["toctree"]


def theme_sidebar(builder, pagename: str, tocs) -> str:
    """The theme's own sidebar of ``pagename``."""
    return get_navigation_tree(page_toctree(builder, pagename, tocs)(**SIDEBAR))


def folder_of(pagename: str) -> str:
    return pagename.rpartition("/")[0]


def fast_sidebar(builder, pagename: str, folders: dict) -> str:
    """The folder's tree marked for ``pagename``."""
    folder = folder_of(pagename)
    if folder not in folders:
        folders[folder] = _NAVIGATION.folder_tree(builder, folder)
    unknown = f"{folder}/{_NAVIGATION.UNKNOWN_PAGE}" if folder else _NAVIGATION.UNKNOWN_PAGE
    return folders[folder].for_page(builder.get_relative_uri(unknown, pagename))


def test_the_theme_asks_for_the_tree_the_hook_answers(site):
    asked = []
    furo._compute_navigation_tree({"toctree": lambda **kwargs: asked.append(kwargs) or ""})
    assert asked == [SIDEBAR]


def test_the_comparison_tells_one_pages_marks_from_anothers(site):
    tocs, folders = _TITLES.TitlesOnlyTocs(), {}
    one, other = [p for p in site.pages if folder_of(p) == "api/generated"][:2]
    theirs = theme_sidebar(site.builder, one, tocs)
    # the marks are there: the page's own item, and its link to its own top
    assert (
        theirs.count("current-page") == 1
        and 'class="current reference internal" href="#"' in theirs
    )
    assert fast_sidebar(site.builder, other, folders) != theirs
    assert fast_sidebar(site.builder, one, folders) == theirs


def test_every_page_gets_the_sidebar_the_theme_draws(site):
    assert len(site.pages) > 150 and {"index", "genindex", "search"} <= set(site.pages)
    assert len({folder_of(p) for p in site.pages}) >= 3
    tocs, folders = _TITLES.TitlesOnlyTocs(), {}
    differ, missing, marked = [], [], set()
    for page in site.pages:
        theirs = theme_sidebar(site.builder, page, tocs)
        if "current-page" in theirs:
            marked.add(page)
        if fast_sidebar(site.builder, page, folders) != theirs:
            differ.append(page)
        if theirs not in (site.html / f"{page}.html").read_text(encoding="utf-8"):
            missing.append(page)
    assert None not in folders.values()  # every folder was served by its tree
    assert differ == [] and missing == []
    # every page a table of contents lists is marked on its own sidebar; the root page, the
    # index and the search page, which none lists, are not
    listed = {page for pages in site.app.env.toctree_includes.values() for page in pages}
    assert len(listed) > 150 and marked == listed
    assert {"index", "genindex", "search"} <= set(site.pages) - marked


def test_the_folders_first_page_decides_and_the_rest_follow(site):
    sidebars = _NAVIGATION.SidebarNavigation()
    first, second = [p for p in site.pages if folder_of(p) == "auto_examples"][:2]
    # the theme's tree of the first page differs: it is kept, and the folder falls back
    assert sidebars.tree(site.builder, first, lambda: "the theme's") == "the theme's"
    assert sidebars.tree(site.builder, second, lambda: "unused") is None
    index = fast_sidebar(site.builder, "index", {})
    assert sidebars.tree(site.builder, "index", lambda: index) == index


def test_an_only_node_in_a_table_of_contents_leaves_the_sidebar_to_the_theme(site):
    env, sidebars = site.app.env, _NAVIGATION.SidebarNavigation()
    context = {"toctree": page_toctree(site.builder, "model", _TITLES.TitlesOnlyTocs())}
    whole = context["toctree"]
    sidebars.before_theme(site.app, "model", "page.html", context, None)
    # served: the theme's call is answered with an empty tree, and the page's put in its place
    context["furo_navigation_tree"] = furo._compute_navigation_tree(context)
    assert context["furo_navigation_tree"] == ""
    sidebars.after_theme(site.app, "model", "page.html", context, None)
    assert context["toctree"] is whole and "_sidebar_navigation" not in context
    assert context["furo_navigation_tree"] == theme_sidebar(
        site.builder, "model", _TITLES.TitlesOnlyTocs()
    )

    own = env.tocs["model"]
    env.tocs["model"] = own.deepcopy()
    env.tocs["model"][0] += addnodes.only("", expr="latex")
    try:
        assert _NAVIGATION.folder_tree(site.builder, "") is None
        sidebars.reset()
        sidebars.before_theme(site.app, "model", "page.html", context, None)
        assert context["toctree"] is whole and "_sidebar_navigation" not in context
    finally:
        env.tocs["model"] = own


def test_another_builder_leaves_the_sidebar_to_the_theme(site):
    # the same builder's state under the directory builder's class, whose URIs differ
    dirhtml = DirectoryHTMLBuilder.__new__(DirectoryHTMLBuilder)
    dirhtml.__dict__.update(vars(site.builder))
    assert _NAVIGATION.folder_tree(dirhtml, "") is None
    context = {"toctree": page_toctree(site.builder, "index", _TITLES.TitlesOnlyTocs())}
    whole = context["toctree"]
    _NAVIGATION.SidebarNavigation().before_theme(
        SimpleNamespace(builder=dirhtml), "index", "page.html", context, None
    )
    assert context["toctree"] is whole and "_sidebar_navigation" not in context
