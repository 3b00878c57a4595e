"""The sidebar's toctree resolved from the pages' titles instead of their whole tables of contents.

The theme draws the sidebar of every page from the global toctree with titles only
(``toctree(titles_only=True, collapse=False, ...)``). Sphinx resolves it by deep-copying the
whole table of contents of every page of the site, every section and every documented object
of the API pages, and then dropping all of it but the pages' titles and their toctrees: once
per page, so the cost grows with the square of the site. Here each page's table of contents is
cut once per build to what that titles-only pass keeps, and the sidebar's toctree is resolved
from the cut tables; the resolved tree, and so the page, is the same.

A page whose table of contents holds an ``only`` node or whose ``tocdepth`` is set keeps its
whole table (Sphinx's copy treats those before the titles-only pass). Every other toctree call
(a collapsed one, the page's own table of contents) reads the whole tables as before.
"""

from __future__ import annotations

from docutils import nodes
from sphinx import addnodes


def titles_only_toc(toc: nodes.bullet_list) -> nodes.bullet_list:
    """What a titles-only toctree keeps of a page's table of contents ``toc``, as a copy.

    Each top-level entry keeps its title and, in place of its sections, the toctrees found
    anywhere under it (the rule of Sphinx's ``_entries_from_toctree`` with ``titles_only``).
    """
    cut = toc.copy()
    for top_level in toc.children:
        if not isinstance(top_level, nodes.list_item) or len(top_level) <= 1:
            cut += top_level.deepcopy()
            continue
        item = top_level.copy()
        item += top_level[0].deepcopy()
        subtrees = [t.deepcopy() for t in top_level.findall(addnodes.toctree)]
        if subtrees:  # the second child holds the toctrees; without any, it goes
            second = top_level[1].copy()
            second += subtrees
            item += second
        item += [child.deepcopy() for child in top_level.children[2:]]
        cut += item
    return cut


def cuttable(env, docname: str) -> bool:
    """Whether the titles-only pass reads ``docname``'s table of contents as its cut gives it."""
    toc = env.tocs[docname]
    return (
        not env.metadata.get(docname, {}).get("tocdepth")
        and next(iter(toc.findall(addnodes.only)), None) is None
        and all(isinstance(top, nodes.list_item) for top in toc.children)
    )


class TitlesOnlyTocs:
    """The cut tables of contents of one build, made at the first sidebar that needs them."""

    def __init__(self) -> None:
        self.source: dict | None = None
        self.cut: dict = {}

    def reset(self, app=None, env=None) -> None:
        """Forget the cut tables (after a read, whose tables may differ)."""
        self.source, self.cut = None, {}

    def of(self, env) -> dict:
        """``{docname: table of contents}``: the cut table of every cuttable page, else its own."""
        if self.source is not env.tocs:
            self.cut = {
                name: titles_only_toc(toc) if cuttable(env, name) else toc
                for name, toc in env.tocs.items()
            }
            self.source = env.tocs
        return self.cut


def _sidebar_toctree(tocs: TitlesOnlyTocs):
    def page_context(app, pagename, templatename, context, doctree) -> None:
        whole = context.get("toctree")
        if whole is None:
            return
        env = app.builder.env

        def toctree(**kwargs):
            if not kwargs.get("titles_only") or kwargs.get("collapse", True):
                return whole(**kwargs)
            own = env.tocs
            env.tocs = tocs.of(env)
            try:
                return whole(**kwargs)
            finally:
                env.tocs = own

        context["toctree"] = toctree

    return page_context


def setup(app):
    """Register the hooks (a Sphinx extension entry point)."""
    tocs = TitlesOnlyTocs()
    app.connect("env-updated", tocs.reset)
    # before the theme's own page-context hook (priority 500), which draws the sidebar
    app.connect("html-page-context", _sidebar_toctree(tocs), priority=400)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
