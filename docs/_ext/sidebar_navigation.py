"""The theme's sidebar navigation drawn once per folder of pages, then marked for each page.

furo draws every page's sidebar from the site's whole titles-only toctree
(``toctree(collapse=False, titles_only=True, maxdepth=-1, includehidden=True)``), which it rewrites
with BeautifulSoup (``furo.navigation.get_navigation_tree``): a label and a checkbox on every item
with children. It does both once per page. The tree is the same on every page but for

* the links' relative URIs, which depend on the page's folder, and its own links, which go to
  ``#`` or to their anchor;
* the page's marks. Sphinx (``_toctree_add_classes``) gives the class ``current`` to every item,
  list and link on the branch of each link to the page without an anchor; furo then adds
  ``current-page`` to the last item (in the page's order) with ``current`` and checks the
  checkbox of every such item that has one.

Here each folder's tree is resolved for a page name in that folder that no page has (so nothing
is marked), with a marker class on every item, list and link, rendered and rewritten by furo once;
a page's sidebar is that HTML with each marker replaced by the page's mark or by nothing, a
``checked`` attribute on the checkboxes of its branch and its own links' URIs cut to their anchor.
The folder's tree is resolved by Sphinx (``global_toctree_for_doc``) from the whole tables of
contents, where the theme's computation reads the cut ones of ``titles_toctree`` (the same tree).
Before the theme's page-context hook, the theme's sidebar call of ``toctree`` is answered with an
empty tree (which the theme leaves as it is), and after it the page's tree is put in its place.

A page gets the theme's own computation (nothing of this module) when

* the builder is not Sphinx's ``StandaloneHTMLBuilder`` itself (dirhtml, singlehtml and other
  builders make their URIs and toctrees otherwise);
* a page's table of contents holds an ``only`` node (Sphinx copies the tables of the page's
  ancestors whole and the others cut by the build's tags, so the tree depends on the page);
* in its folder's tree an item, list or link already has the class ``current``, a link sits under
  another node than a paragraph, item or list or beside another node in its paragraph (Sphinx's
  marking then skips nodes), a link's relative URI holds a character that HTML escapes, or a
  marker is not found where the rendered HTML should hold it;
* the theme's hook calls ``toctree`` with other arguments than the ones above, or not at all;
* its folder's first page (for which both are computed, and the theme's kept) gets another tree
  from the theme than from its folder's: then every page of that folder.

Between the two hooks (priorities 450 and 550) a page-context hook that calls ``toctree`` with the
sidebar's arguments gets the empty tree too. The toctree's warnings (a missing page, a circular
reference) come once per folder, not once per page.
"""

from __future__ import annotations

import re
from itertools import pairwise

from docutils import nodes
from furo.navigation import get_navigation_tree
from sphinx import addnodes
from sphinx.builders.html import StandaloneHTMLBuilder
from sphinx.environment.adapters.toctree import global_toctree_for_doc
from sphinx.util import url_re

#: the arguments of the theme's sidebar call of ``toctree``
SIDEBAR = {"collapse": False, "titles_only": True, "maxdepth": -1, "includehidden": True}
#: a page name in a folder that no page has (no file name holds a NUL)
UNKNOWN_PAGE = "\x00"
_MARKER = "hmvsidebarmark"
_ESCAPED = re.compile(r"[&<>\"'\s]")


class _Unservable(Exception):
    """The folder's tree is not one whose marks this module can set (see the module's notes)."""


def _class_attribute(tokens: list[str]) -> str:
    return f' class="{" ".join(tokens)}"' if tokens else ""


class FolderTree:
    """The sidebar of the pages of one folder, as the theme's HTML with the marks left to set.

    Parameters
    ----------
    html : str
        The theme's rewritten HTML of the folder's tree with a marker class on every item, list
        and link (marker ``k`` on the ``k``-th of them in document order).
    kinds : list of str
        ``"li"``, ``"ul"`` or ``"a"``: what carries each marker.
    links : list of tuple
        ``(marker, relative URI, anchor, markers of its branch)`` of every internal link; the
        branch holds the link's own marker and those of the items and lists above it.
    """

    def __init__(self, html: str, kinds: list[str], links: list[tuple]) -> None:
        if html.count(_MARKER) != len(kinds):
            raise _Unservable("a marker is missing or repeated")
        self.kinds = kinds
        # a slot: (start, end, unmarked text, text on the branch, text on the page's own item)
        slots = [self._class_slot(html, k) for k in range(len(kinds))]
        checkbox, href = {}, {}  # an item's marker -> its checkbox's slot; a link's -> its URI's
        uris = {marker: uri for marker, uri, _, _ in links}
        for k, kind in enumerate(kinds):
            start, end = slots[k][:2]
            if kind == "li" and "has-children" in html[start:end]:
                checkbox[k] = len(slots)
                slots.append(self._checkbox_slot(html, end))
            elif kind == "a" and k in uris:
                href[k] = len(slots)
                slots.append(self._href_slot(html, end, uris[k]))
        order = sorted(range(len(slots)), key=lambda i: slots[i][0])
        if any(slots[a][1] > slots[b][0] for a, b in pairwise(order)):
            raise _Unservable("the marks overlap")
        position = {slot: n for n, slot in enumerate(order)}
        bounds = [0] + [edge for i in order for edge in slots[i][:2]] + [len(html)]
        self.text = [html[bounds[n] : bounds[n + 1]] for n in range(0, len(bounds), 2)]
        self.unmarked = [slots[i][2] for i in order]
        self.marked = [slots[i][3] for i in order]
        self.paged = [slots[i][4] for i in order]
        self.slot = [position[k] for k in range(len(kinds))]
        self.checkbox = {k: position[s] for k, s in checkbox.items()}
        self.href = {k: position[s] for k, s in href.items()}
        self.links: dict[str, list[tuple]] = {}
        for marker, uri, anchor, branch in links:
            self.links.setdefault(uri, []).append((marker, anchor, branch))

    @staticmethod
    def _class_slot(html: str, k: int) -> tuple:
        marker = f"{_MARKER}{k:06d}"
        at = html.find(marker)
        start = html.rfind(' class="', 0, at)
        end = html.find('"', at)
        if at < 0 or start < 0 or '"' in html[start + 8 : at]:
            raise _Unservable(f"marker {k} is not in a class attribute")
        tokens = html[start + 8 : end].split(" ")
        if "current" in tokens or "current-page" in tokens:
            raise _Unservable(f"marker {k} is on a node with the class current")
        i = tokens.index(marker)
        before, after = tokens[:i], tokens[i + 1 :]
        return (
            start,
            end + 1,
            _class_attribute(before + after),
            _class_attribute([*before, "current", *after]),
            _class_attribute([*before, "current", *after, "current-page"]),
        )

    @staticmethod
    def _checkbox_slot(html: str, item_end: int) -> tuple:
        # the item's link, then the checkbox furo puts after it (attributes in name order)
        if not html.startswith("><a ", item_end):
            raise _Unservable("an item with children does not start with its link")
        link_end = html.find("</a>", item_end) + len("</a>")
        tag_end = html.find("/>", link_end)
        at = html.find(' class="toctree-checkbox"', link_end, tag_end)
        if not html.startswith("<input aria-label=", link_end) or at < 0:
            raise _Unservable("an item's checkbox is not after its link")
        return (at, at, "", ' checked=""', ' checked=""')

    @staticmethod
    def _href_slot(html: str, link_class_end: int, uri: str) -> tuple:
        start = link_class_end + len(' href="')
        end = html.find('"', start)
        value = html[start:end]
        if not html.startswith(' href="', link_class_end) or not value.startswith(uri):
            raise _Unservable("a link's URI is not where its marker is")
        own = value[len(uri) :] or "#"  # on its own page a link keeps its anchor
        return (start, end, value, own, own)

    def for_page(self, uri: str) -> str:
        """The theme's HTML sidebar of the page at ``uri``, its URI relative to the folder."""
        texts = list(self.unmarked)
        branch: set[int] = set()
        for marker, anchor, above in self.links.get(uri, ()):
            texts[self.href[marker]] = self.marked[self.href[marker]]
            if not anchor:
                branch.update(above)
        last_item = max((k for k in branch if self.kinds[k] == "li"), default=None)
        for k in branch:
            slot = self.slot[k]
            texts[slot] = self.paged[slot] if k == last_item else self.marked[slot]
            if k in self.checkbox:
                texts[self.checkbox[k]] = self.marked[self.checkbox[k]]
        out = [self.text[0]]
        for text, after in zip(texts, self.text[1:]):
            out += (text, after)
        return "".join(out)


def _marked_tree(tree: nodes.Element) -> tuple[list[str], list[tuple]]:
    """Put a marker class on every item, list and internal link of the resolved ``tree``."""
    kinds, links, marker_of = [], [], {}
    for node in tree.findall(nodes.Element):
        if isinstance(node, nodes.list_item):
            kind = "li"
        elif isinstance(node, nodes.bullet_list):
            kind = "ul"
        elif isinstance(node, nodes.reference) and url_re.match(node.get("refuri", "")) is None:
            kind = "a"
        else:
            continue
        marker_of[id(node)] = len(kinds)
        node["classes"].append(f"{_MARKER}{len(kinds):06d}")
        kinds.append(kind)
        if kind != "a":
            continue
        refuri, anchor = node.get("refuri"), node.get("anchorname", "")
        if refuri is None or not refuri.endswith(anchor):
            raise _Unservable("a link without its relative URI")
        uri = refuri[: len(refuri) - len(anchor)]
        if _ESCAPED.search(uri) or not uri:
            raise _Unservable(f"a link's URI {uri!r} is escaped in HTML")
        parent = node.parent
        if sum(isinstance(child, nodes.Element) for child in parent.children) != 1:
            raise _Unservable("a link shares its paragraph")
        branch = [marker_of[id(node)]]
        while parent is not None:
            if isinstance(parent, (nodes.list_item, nodes.bullet_list)):
                branch.append(marker_of[id(parent)])
            elif not isinstance(parent, addnodes.compact_paragraph):
                raise _Unservable(f"a link under a {parent.tagname} node")
            parent = parent.parent
        links.append((branch[0], uri, anchor, branch))
    return kinds, links


def folder_tree(builder: StandaloneHTMLBuilder, folder: str) -> FolderTree | None:
    """The sidebar of the pages in ``folder`` (``""`` at the top), or None to leave it to furo."""
    env = builder.env
    if type(builder) is not StandaloneHTMLBuilder:
        return None
    if any(next(toc.findall(addnodes.only), None) is not None for toc in env.tocs.values()):
        return None
    page = f"{folder}/{UNKNOWN_PAGE}" if folder else UNKNOWN_PAGE
    tree = global_toctree_for_doc(env, page, builder, tags=builder.tags, **SIDEBAR)
    if tree is None:
        return FolderTree("", [], [])
    try:
        kinds, links = _marked_tree(tree)
        return FolderTree(
            get_navigation_tree(builder.render_partial(tree)["fragment"]), kinds, links
        )
    except _Unservable:
        return None


class SidebarNavigation:
    """The folders' sidebars of one build, each made at the folder's first page."""

    def __init__(self) -> None:
        self.folders: dict[str, FolderTree | None] = {}

    def reset(self, app=None, env=None) -> None:
        """Forget the folders' sidebars (after a read, whose tables of contents may differ)."""
        self.folders = {}

    def tree(self, builder, pagename: str, furo_tree) -> str | None:
        """The theme's sidebar of ``pagename``, or None to leave it to furo.

        ``furo_tree()`` is the theme's own computation; it is compared at each folder's first page.
        """
        folder = pagename.rpartition("/")[0]
        first = folder not in self.folders
        if first:
            self.folders[folder] = folder_tree(builder, folder)
        served = self.folders[folder]
        if served is None:
            return None
        page = builder.get_relative_uri(
            f"{folder}/{UNKNOWN_PAGE}" if folder else UNKNOWN_PAGE, pagename
        )
        fast = served.for_page(page)
        if first:
            theirs = furo_tree()
            if theirs != fast:
                self.folders[folder] = None
            return theirs
        return fast

    def before_theme(self, app, pagename, templatename, context, doctree) -> None:
        """Answer the theme's sidebar call of ``toctree`` with an empty tree, if served here."""
        whole = context.get("toctree")
        if whole is None:
            return
        tree = self.tree(app.builder, pagename, lambda: get_navigation_tree(whole(**SIDEBAR)))
        if tree is None:
            return
        asked = []

        def toctree(**kwargs):
            if kwargs == SIDEBAR:
                asked.append(True)
                return ""
            return whole(**kwargs)

        context["toctree"] = toctree
        context["_sidebar_navigation"] = (whole, tree, asked)

    @staticmethod
    def after_theme(app, pagename, templatename, context, doctree) -> None:
        """Put the page's sidebar where the theme's empty one is, and ``toctree`` back."""
        held = context.pop("_sidebar_navigation", None)
        if held is None:
            return
        whole, tree, asked = held
        context["toctree"] = whole
        if asked and context.get("furo_navigation_tree") == "":
            context["furo_navigation_tree"] = tree


def setup(app):
    """Register the hooks (a Sphinx extension entry point)."""
    sidebars = SidebarNavigation()
    app.connect("env-updated", sidebars.reset)
    # around the theme's own page-context hook (priority 500), which draws the sidebar; after
    # titles_toctree's (400), whose toctree the theme's computation uses where this one does not
    app.connect("html-page-context", sidebars.before_theme, priority=450)
    app.connect("html-page-context", sidebars.after_theme, priority=550)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
