"""A report as data (sections of text, tables and figures) and its Markdown/HTML renderings."""

from __future__ import annotations

import base64
import html
import math
import re
from dataclasses import dataclass, field
from pathlib import Path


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


_INLINE = [(re.compile(r"`([^`]+)`"), r"<code>\1</code>"),
           (re.compile(r"\*\*([^*]+)\*\*"), r"<strong>\1</strong>"),
           (re.compile(r"(?<![*\w])\*([^*\n]+)\*(?!\w)"), r"<em>\1</em>")]


def _inline(text: str) -> str:
    text = html.escape(text, quote=False)
    for pattern, repl in _INLINE:
        text = pattern.sub(repl, text)
    return text


def _paragraph_html(text: str) -> str:
    lines = text.splitlines()
    if lines and all(line.lstrip().startswith(("- ", "* ")) for line in lines):
        items = "".join(f"<li>{_inline(line.lstrip()[2:])}</li>" for line in lines)
        return f"<ul>{items}</ul>"
    return f"<p>{_inline(' '.join(lines))}</p>"


def _cell(value) -> str:
    numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
    return f"<td class='n'>{fmt(value)}</td>" if numeric else f"<td>{_inline(fmt(value))}</td>"


def seconds(value) -> str:
    """A time for prose: ``1.11 s``, or ``never`` (not settled)."""
    text = fmt(value)
    return text if text == "never" else f"{text} s"


def to_html(title: str, sections: list[Section], folder: Path) -> str:
    """A self-contained HTML page: figures embedded as base64 PNG, no external resources."""
    css = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.45;color:#222}"
           "table{border-collapse:collapse;margin:.5em 0 1.2em}td,th{border:1px solid #bbb;padding:3px 8px;"
           "text-align:left;vertical-align:top}td.n{text-align:right}th{background:#eee}img{max-width:100%}figure{margin:1em 0}"
           "figcaption{font-style:italic;color:#444}code{background:#f3f3f3;padding:0 3px}")
    out = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
           f"<style>{css}</style></head><body><h1>{html.escape(title)}</h1>"]
    for s in sections:
        out.append(f"<h2>{html.escape(s.title)}</h2>")
        for b in s.blocks:
            if isinstance(b, str):
                out.append(_paragraph_html(b))
            elif isinstance(b, Table):
                cap = f"<caption>{_inline(b.caption)}</caption>" if b.caption else ""
                head = "".join(f"<th>{_inline(str(h))}</th>" for h in b.headers)
                body = "".join("<tr>" + "".join(_cell(c) for c in r) + "</tr>" for r in b.rows)
                out.append(f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
            elif isinstance(b, Figure):
                data = base64.b64encode((folder / b.file).read_bytes()).decode("ascii")
                out.append(f"<figure><img alt='{html.escape(b.caption, quote=True)}' "
                           f"data-file='{html.escape(b.file)}' src='data:image/png;base64,{data}'>"
                           f"<figcaption>{_inline(b.caption)}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out)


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
