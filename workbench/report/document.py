"""A report as data (sections of text, tables and figures) and its Markdown and HTML renderings.

The text blocks are Markdown; the HTML page is rendered from the jinja2 template
``templates/report.html.j2``, the Markdown of each block by markdown-it (CommonMark).
"""

from __future__ import annotations

import base64
from dataclasses import dataclass, field
from pathlib import Path

import jinja2
from markdown_it import MarkdownIt

from analysis.metrics import NOT_SETTLED
from workbench.formatting import fmt


@dataclass
class Table:
    """A table: header row and data rows (cells already formatted or plain numbers).

    Attributes
    ----------
    headers : list
        Header cells (text, with the unit in brackets where a column has one).
    rows : list of list
        Data rows, one cell per header: Markdown text, or a number, bool, None (absent),
        :data:`analysis.metrics.NOT_SETTLED`, dict or list that :func:`fmt` formats when the
        table is rendered.
    caption : str
        Markdown caption shown above the table ('' for none).
    """

    headers: list
    rows: list
    caption: str = ""


@dataclass
class Figure:
    """A figure file in the report folder, with its caption.

    Attributes
    ----------
    file : str
        File name of the PNG, relative to the report folder.
    caption : str
        Markdown caption, also the image's alternative text.
    """

    file: str
    caption: str


@dataclass
class Section:
    """A titled section: a list of blocks (str paragraphs in Markdown, Table, Figure).

    Attributes
    ----------
    title : str
        Section heading.
    blocks : list
        The section's content in order: str (a Markdown paragraph), :class:`Table` or
        :class:`Figure`.
    """

    title: str
    blocks: list = field(default_factory=list)

    def text(self, paragraph: str) -> Section:
        """Append a paragraph.

        Parameters
        ----------
        paragraph : str
            Markdown text (a list when its lines start with a dash and a space).

        Returns
        -------
        Section
            This section, for chaining.
        """
        self.blocks.append(paragraph)
        return self

    def table(self, headers, rows, caption: str = "") -> Section:
        """Append a table (headers and rows copied into lists).

        Parameters
        ----------
        headers : iterable
            Header cells.
        rows : iterable of iterable
            Data rows, one cell per header (:class:`Table`).
        caption : str
            Markdown caption ('' for none).

        Returns
        -------
        Section
            This section, for chaining.
        """
        self.blocks.append(Table(list(headers), [list(r) for r in rows], caption))
        return self

    def figure(self, file: str, caption: str) -> Section:
        """Append a figure.

        Parameters
        ----------
        file : str
            PNG file name, relative to the report folder.
        caption : str
            Markdown caption.

        Returns
        -------
        Section
            This section, for chaining.
        """
        self.blocks.append(Figure(file, caption))
        return self


#: the footnote of a table with an absent value (a ``None`` cell, shown as "-")
ABSENT_NOTE = "'-': no value (no run, or the quantity does not apply to this row)."


def _absent(value) -> bool:
    """Whether :func:`fmt` shows an absent value ("-") in this cell."""
    if isinstance(value, dict):
        return any(_absent(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return any(_absent(v) for v in value)
    return value is None


def table_caption(table: Table) -> str:
    """A table's caption with the footnote of its absent values.

    Parameters
    ----------
    table : Table
        Any table.

    Returns
    -------
    str
        ``table.caption``, followed by :data:`ABSENT_NOTE` when a cell holds None (in a dict or
        a list too) and the caption does not explain "-" itself.
    """
    absent = any(_absent(c) for row in table.rows for c in row)
    if not absent or "'-'" in table.caption:
        return table.caption
    return f"{table.caption} {ABSENT_NOTE}".strip()


def to_markdown(title: str, sections: list[Section]) -> str:
    """The report as GitHub-flavoured Markdown (figures as relative image links).

    Parameters
    ----------
    title : str
        The page title (a level-1 heading).
    sections : list of Section
        The sections in order, each a level-2 heading.

    Returns
    -------
    str
        The page: paragraphs as they are, tables with their caption in italics above and each cell
        by :func:`fmt` (``|`` escaped), figures as an image link followed by the caption in
        italics; one newline at the end.
    """
    out = [f"# {title}", ""]
    for s in sections:
        out += [f"## {s.title}", ""]
        for b in s.blocks:
            if isinstance(b, str):
                out += [b, ""]
            elif isinstance(b, Table):
                caption = table_caption(b)
                if caption:
                    out += [f"*{caption}*", ""]
                out.append("| " + " | ".join(str(h).replace("|", "\\|") for h in b.headers) + " |")
                out.append("|" + "---|" * len(b.headers))
                out += [
                    "| " + " | ".join(fmt(c).replace("|", "\\|") for c in r) + " |" for r in b.rows
                ]
                out.append("")
            elif isinstance(b, Figure):
                out += [f"![{b.caption}]({b.file})", "", f"*{b.caption}*", ""]
    return "\n".join(out).rstrip() + "\n"


_MARKDOWN = MarkdownIt(
    "commonmark", {"html": False}
)  # raw HTML in a paragraph is escaped, not passed
_TEMPLATES = jinja2.Environment(
    loader=jinja2.PackageLoader("workbench.report", "templates"),
    autoescape=jinja2.select_autoescape(["html", "j2"]),
    trim_blocks=True,
    lstrip_blocks=True,
    undefined=jinja2.StrictUndefined,
)


def _inline(text: str) -> str:
    """One line of the report's Markdown (code, emphasis, links) as HTML."""
    return _MARKDOWN.renderInline(str(text))


def _cell(value) -> dict:
    # a number, and a settling time that was not reached, align as numbers
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    numeric = number or value is NOT_SETTLED
    return {"numeric": numeric, "html": _inline(fmt(value))}


def _block(block, folder: Path) -> dict:
    if isinstance(block, str):
        return {"kind": "text", "html": _MARKDOWN.render(block)}
    if isinstance(block, Table):
        caption = table_caption(block)
        return {
            "kind": "table",
            "caption": _inline(caption) if caption else "",
            "headers": [_inline(str(h)) for h in block.headers],
            "rows": [[_cell(c) for c in row] for row in block.rows],
        }
    data = base64.b64encode((folder / block.file).read_bytes()).decode("ascii")
    return {
        "kind": "figure",
        "file": block.file,
        "alt": block.caption,
        "caption": _inline(block.caption),
        "data": data,
    }


def to_html(title: str, sections: list[Section], folder: Path) -> str:
    """The report page as HTML, from the template ``templates/report.html.j2``.

    Figures are embedded as base64 PNG; the only links are to the data files beside it
    (``metrics.json``, ``metrics.csv``, ``config.toml``). Markdown is rendered to HTML by
    markdown-it with raw HTML escaped; the template marks those fragments ``safe`` and escapes
    everything else (titles, file names, alt texts).

    Parameters
    ----------
    title : str
        The page title.
    sections : list of Section
        The sections in order.
    folder : Path
        The report folder holding every figure's file (read to embed it).

    Returns
    -------
    str
        The HTML page.
    """
    view = [{"title": s.title, "blocks": [_block(b, folder) for b in s.blocks]} for s in sections]
    return _TEMPLATES.get_template("report.html.j2").render(title=title, sections=view)


def flatten(data, prefix: str = "") -> list[tuple[str, object]]:
    """Dotted-key leaves of nested dicts and lists (for metrics.csv).

    Parameters
    ----------
    data : object
        Nested dicts and lists; any other value (a list of numbers too) is a leaf.
    prefix : str
        Key of ``data`` itself ('' at the top).

    Returns
    -------
    list of tuple of (str, object)
        ``(key, leaf)`` in the order of ``data``: dict keys joined by ``.``, the items of a list of
        dicts as ``[<its "id">]`` (or ``[<index>]`` when it has no ``id``).
    """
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


_UNITS = (
    ("_Nm_per_s", "N m/s"),
    ("_N2m2s", "N^2 m^2 s"),
    ("_Nms", "N m s"),
    ("_Nm", "N m"),
    ("_rad_s", "rad/s"),
    ("_deg_s", "deg/s"),
    ("_deg", "deg"),
    ("_s", "s"),
    ("_Hz", "Hz"),
    ("fraction", "1"),
    ("ratio", "1"),
)


def unit_of(key: str) -> str:
    """Unit of a flattened metric key, from its name's suffix ('' when it has none).

    Parameters
    ----------
    key : str
        A key of :func:`flatten` (``methods.ptadp.channels.roll.peak_moment_Nm``).

    Returns
    -------
    str
        "s" for a key under ``settling_time_s`` (its leaf is the threshold), else the unit of the
        first suffix of ``_UNITS`` the leaf ends with, in that order ("N m/s", "N^2 m^2 s", "N m s",
        "N m", "rad/s", "deg/s", "deg", "s", "Hz", "1" for a fraction or a ratio): a compound suffix
        is tried before its last part, so ``omega_B_rad_s`` is in rad/s, not s.
    """
    leaf = key.rsplit(".", 1)[-1]
    if ".settling_time_s." in key:
        return "s"
    for suffix, unit in _UNITS:
        if leaf.endswith(suffix):
            return unit
    return ""
