"""A report as data (sections of text, tables and figures) and its Markdown and HTML renderings.

The text blocks are Markdown; the HTML page is rendered from the jinja2 template
``templates/report.html.j2``, the Markdown of each block by markdown-it (CommonMark).
"""

from __future__ import annotations

import base64
import math
from dataclasses import dataclass, field
from pathlib import Path

import jinja2
from markdown_it import MarkdownIt


@dataclass
class Table:
    """A table: header row and data rows (cells already formatted or plain numbers)."""

    headers: list
    rows: list
    caption: str = ""


@dataclass
class Figure:
    """A figure file in the report folder, with its caption."""

    file: str
    caption: str


@dataclass
class Section:
    """A titled section: a list of blocks (str paragraphs in Markdown, Table, Figure)."""

    title: str
    blocks: list = field(default_factory=list)

    def text(self, paragraph: str) -> "Section":
        self.blocks.append(paragraph)
        return self

    def table(self, headers, rows, caption: str = "") -> "Section":
        self.blocks.append(Table(list(headers), [list(r) for r in rows], caption))
        return self

    def figure(self, file: str, caption: str) -> "Section":
        self.blocks.append(Figure(file, caption))
        return self


def fmt(value, digits: int = 4) -> str:
    """A number for a table: ``never`` for None/inf (never settled), compact otherwise."""
    if value is None:
        return "never"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        if isinstance(value, float) and math.isinf(value):
            return "never"
        if isinstance(value, float) and math.isnan(value):
            return "n/a"
        if isinstance(value, int):
            return str(value)
        if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
            return f"{value:.{digits - 1}e}"
        return f"{value:.{digits}g}"
    return str(value)


def to_markdown(title: str, sections: list[Section]) -> str:
    """The report as GitHub-flavoured Markdown (figures as relative image links)."""
    out = [f"# {title}", ""]
    for s in sections:
        out += [f"## {s.title}", ""]
        for b in s.blocks:
            if isinstance(b, str):
                out += [b, ""]
            elif isinstance(b, Table):
                if b.caption:
                    out += [f"*{b.caption}*", ""]
                out.append("| " + " | ".join(str(h).replace("|", "\\|") for h in b.headers) + " |")
                out.append("|" + "---|" * len(b.headers))
                out += ["| " + " | ".join(fmt(c).replace("|", "\\|") for c in r) + " |" for r in b.rows]
                out.append("")
            elif isinstance(b, Figure):
                out += [f"![{b.caption}]({b.file})", "", f"*{b.caption}*", ""]
    return "\n".join(out).rstrip() + "\n"


_MARKDOWN = MarkdownIt("commonmark", {"html": False})   # raw HTML in a paragraph is escaped, not passed
_TEMPLATES = jinja2.Environment(loader=jinja2.PackageLoader("workbench.report", "templates"),
                                autoescape=jinja2.select_autoescape(["html", "j2"]), trim_blocks=True,
                                lstrip_blocks=True, undefined=jinja2.StrictUndefined)


def _inline(text: str) -> str:
    """One line of the report's Markdown (code, emphasis, links) as HTML."""
    return _MARKDOWN.renderInline(str(text))


def _cell(value) -> dict:
    numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
    return {"numeric": numeric, "html": _inline(fmt(value))}


def seconds(value) -> str:
    """A time for prose: ``1.11 s``, or ``never`` (not settled)."""
    text = fmt(value)
    return text if text == "never" else f"{text} s"


def _block(block, folder: Path) -> dict:
    if isinstance(block, str):
        return {"kind": "text", "html": _MARKDOWN.render(block)}
    if isinstance(block, Table):
        return {"kind": "table", "caption": _inline(block.caption) if block.caption else "",
                "headers": [_inline(str(h)) for h in block.headers],
                "rows": [[_cell(c) for c in row] for row in block.rows]}
    data = base64.b64encode((folder / block.file).read_bytes()).decode("ascii")
    return {"kind": "figure", "file": block.file, "alt": block.caption, "caption": _inline(block.caption),
            "data": data}


def to_html(title: str, sections: list[Section], folder: Path) -> str:
    """The report page (template ``templates/report.html.j2``): figures embedded as base64 PNG; the
    only links are to the data files beside it (``metrics.json``, ``metrics.csv``, ``config.toml``).

    Markdown is rendered to HTML by markdown-it with raw HTML escaped; the template marks those
    fragments ``safe`` and escapes everything else (titles, file names, alt texts)."""
    view = [{"title": s.title, "blocks": [_block(b, folder) for b in s.blocks]} for s in sections]
    return _TEMPLATES.get_template("report.html.j2").render(title=title, sections=view)


def flatten(data, prefix: str = "") -> list[tuple[str, object]]:
    """Dotted-key leaves of nested dicts and lists (for metrics.csv)."""
    if isinstance(data, dict):
        out = []
        for k, v in data.items():
            out += flatten(v, f"{prefix}.{k}" if prefix else str(k))
        return out
    if isinstance(data, list) and data and all(isinstance(v, dict) for v in data):
        out = []
        for i, v in enumerate(data):
            key = v.get("id", i) if isinstance(v, dict) else i
            out += flatten(v, f"{prefix}[{key}]")
        return out
    return [(prefix, data)]


_UNITS = (("_Nm_per_s", "N m/s"), ("_N2m2s", "N^2 m^2 s"), ("_Nms", "N m s"), ("_Nm", "N m"),
          ("_deg", "deg"), ("_s", "s"), ("_Hz", "Hz"), ("_rad_s", "rad/s"), ("fraction", "1"),
          ("ratio", "1"))


def unit_of(key: str) -> str:
    """Unit of a flattened metric key, from its name's suffix ('' when it has none)."""
    leaf = key.rsplit(".", 1)[-1]
    if ".settling_time_s." in key:
        return "s"
    for suffix, unit in _UNITS:
        if leaf.endswith(suffix):
            return unit
    return ""
