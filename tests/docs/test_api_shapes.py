"""The API reference and the sidebar of the built site have the shapes a reader expects.

Read from the one quick build of the session (``docs_html``, ``tests/docs/conftest.py``):

* an entry naming several fields (``A, B, Bw, C, D : ndarray``) is shown as those names with
  their type, never as its last name with the others as its type (``D (A, B, Bw, C,)``);
* a property whose docstring's first line holds a colon shows that line as its description,
  not the text before the colon as its type;
* no class lists a field both as a variable and as a parameter;
* every gallery example is in the sidebar of every page.

Each shape check is first shown to fail on a planted page of the broken shape.
"""

from __future__ import annotations

import html as html_lib
import importlib
import inspect
import pkgutil
import re
from pathlib import Path

import pytest

from tests.docs.site import DOCS

PACKAGES = ("safeio", "nonlinear", "lpv", "hmv", "analysis", "workbench")
EXAMPLES = tuple(sorted(p.stem for p in (DOCS / "examples").glob("plot_*.py")))

_FIELD = re.compile(r'<dt class="field-\w+">([\w ]+)<span class="colon">:</span></dt>\s*'
                    r'<dd class="field-\w+">(.*?)</dd>', re.DOTALL)
_ITEM_TYPE = re.compile(r"<strong>([^<]+)</strong>\s*\(((?:(?!</li>).)*?)\)", re.DOTALL)
#: the "type" of a garbled entry: the other names, each followed by a comma
_NAMES_LIST = re.compile(r"^(?:\**\w+ ?, ?)+$")
_SINGLE_COLON = re.compile(r"(?<!:):(?!:)")
_CODE_OR_ROLE = re.compile(r"``[^`]*``|:\w+:`[^`]*`|`[^`]*`")


def _text(fragment: str) -> str:
    return " ".join(html_lib.unescape(re.sub(r"<[^>]+>", " ", fragment)).split())


def api_pages(html: Path) -> dict[str, str]:
    folder = html / "api" / "generated"
    return {p.stem: p.read_text(encoding="utf-8") for p in folder.glob("*.html")}


# --- several names in one entry ---------------------------------------------------------------

def garbled_multi_name_entries(page: str) -> list[str]:
    """Field entries shown as one name whose "type" is the other names (it ends in a comma)."""
    return [f"{name} ({_text(kind)})" for _, body in _FIELD.findall(page)
            for name, kind in _ITEM_TYPE.findall(body) if _NAMES_LIST.match(_text(kind))]


def test_the_multi_name_check_fails_on_the_garbled_shape():
    page = ('<dt class="field-odd">Variables<span class="colon">:</span></dt><dd class="field-odd">'
            '<ul><li><p><strong>D</strong> (<em>A, B, Bw, C,</em>) – Shapes</p></li></ul></dd>')
    assert garbled_multi_name_entries(page) == ["D (A, B, Bw, C,)"]


def test_entries_naming_several_fields_show_every_name_and_the_type(docs_html):
    pages = api_pages(docs_html)
    garbled = {m: g for m, page in pages.items() if (g := garbled_multi_name_entries(page))}
    assert garbled == {}
    # DesignPoint's "A, B, Bw, C, D : ndarray", with a space after each comma
    assert "A,B,Bw,C,D(ndarray)" in _text(pages["lpv.linearize"]).replace(" ", "")
    assert "<strong>, </strong>" in pages["lpv.linearize"]


# --- a property's first line ------------------------------------------------------------------

def colon_properties() -> dict[str, list[str]]:
    """``{module: [first line]}`` of the public properties whose docstring's first line has a
    colon."""
    out: dict[str, list[str]] = {}
    for package in PACKAGES:
        for info in pkgutil.walk_packages(importlib.import_module(package).__path__, package + "."):
            if info.name.endswith("__main__"):
                continue
            module = importlib.import_module(info.name)
            for cls in vars(module).values():
                if not (inspect.isclass(cls) and cls.__module__ == module.__name__):
                    continue
                for name, member in vars(cls).items():
                    if isinstance(member, property) and member.__doc__ and not name.startswith("_"):
                        first = inspect.cleandoc(member.__doc__).splitlines()[0]
                        if _SINGLE_COLON.search(_CODE_OR_ROLE.sub("", first)):
                            out.setdefault(module.__name__, []).append(first)
    return out


def garbled_properties(page: str) -> list[str]:
    """Properties shown with a phrase of their docstring as the type and the rest as description.

    The shape: a Type field holding a capitalised phrase ("The true vehicle"), and a description
    that starts in lower case (the text after the colon).
    """
    out = []
    entry = re.compile(r'<dl class="py property">\s*<dt[^>]*id="([^"]+)"(.*?)</dd></dl>', re.DOTALL)
    for match in entry.finditer(page):
        name, body = match.groups()
        description = re.search(r"<dd><p>(.*?)</p>", body, re.DOTALL)
        kinds = [_text(b) for label, b in _FIELD.findall(body) if label == "Type"]
        if description and kinds and _text(description.group(1))[:1].islower() \
                and any(" " in k and k[:1].isupper() for k in kinds):
            out.append(name)
    return out


def test_the_property_check_fails_on_the_garbled_shape():
    page = ('<dl class="py property">\n<dt class="sig" id="m.Scenario.plant">plant</dt>\n'
            '<dd><p>the nominal model with the mismatch applied.</p>\n'
            '<dl class="field-list simple">\n'
            '<dt class="field-odd">Type<span class="colon">:</span></dt>\n'
            '<dd class="field-odd"><p>The true vehicle</p>\n</dd>\n</dl>\n</dd></dl>')
    assert garbled_properties(page) == ["m.Scenario.plant"]


def test_properties_show_their_first_line_as_description(docs_html):
    properties = colon_properties()
    assert sum(map(len, properties.values())) >= 6, properties  # the walk finds the known ones
    pages = api_pages(docs_html)
    garbled = {m: g for m, page in pages.items() if (g := garbled_properties(page))}
    assert garbled == {}
    assert "The true vehicle: the nominal model" in _text(pages["nonlinear.scenario"])


# --- every field once -------------------------------------------------------------------------

def _documented_parameters(qualified: str) -> set[str]:
    """The names the class's own docstring documents under Parameters (both lists are its own)."""
    from numpydoc.docscrape import NumpyDocString

    module, _, name = qualified.rpartition(".")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        return set()
    doc = NumpyDocString(inspect.getdoc(cls) or "")
    return {n.strip() for p in doc["Parameters"] for n in p.name.split(",")}


def doubly_listed_fields(page: str) -> list[str]:
    """``Class.name`` of every name a class lists both under Variables and under Parameters,
    where the class's docstring does not document it as a parameter itself."""
    out = []
    starts = [m.start() for m in re.finditer(r'<dl class="py ', page)]
    for i, start in enumerate(starts):
        if not page.startswith('<dl class="py class', start):
            continue
        chunk = page[start:starts[i + 1] if i + 1 < len(starts) else len(page)]
        title = re.search(r'id="([^"]+)"', chunk)
        fields = {label: {n.strip() for n in re.findall(r"<strong>([^<]+)</strong>", body)}
                  for label, body in _FIELD.findall(chunk)}
        both = fields.get("Variables", set()) & fields.get("Parameters", set())
        qualified = title.group(1) if title else "?"
        out += [f"{qualified}.{name}" for name in sorted(both - _documented_parameters(qualified))]
    return out


def test_the_double_listing_check_fails_on_the_garbled_shape():
    page = ('<dl class="py class"><dt id="m.C">C</dt><dd>'
            '<dt class="field-odd">Variables<span class="colon">:</span></dt><dd class="field-odd">'
            '<p><strong>trim</strong> (Trim)</p></dd>'
            '<dt class="field-even">Parameters<span class="colon">:</span></dt>'
            '<dd class="field-even">'
            '<p><strong>trim</strong> (Trim)</p></dd></dd></dl><dl class="py method">')
    assert doubly_listed_fields(page) == ["m.C.trim"]


def test_no_class_lists_a_field_twice(docs_html):
    pages = api_pages(docs_html)
    doubled = {m: d for m, page in pages.items() if (d := doubly_listed_fields(page))}
    assert doubled == {}


# --- the sidebar ------------------------------------------------------------------------------

@pytest.mark.parametrize("page", ["index.html", "model.html", "auto_examples/index.html",
                                  "api/generated/lpv.analysis.loops.html"])
def test_every_gallery_example_is_in_the_sidebar(docs_html, page):
    text = (docs_html / page).read_text(encoding="utf-8")
    tree = text[text.index('class="sidebar-tree"'):]
    tree = tree[:tree.index("</ul>\n</div>") if "</ul>\n</div>" in tree else len(tree)]
    linked = {Path(href).stem for href in re.findall(r'href="([^"#]*plot_[^"#]*\.html)"', tree)}
    assert len(EXAMPLES) >= 8 and linked == set(EXAMPLES)
