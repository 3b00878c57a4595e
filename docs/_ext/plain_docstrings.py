"""Read the workbench's plain-text docstrings as reStructuredText without losing their maths.

The docstrings write formulas in plain text: ``|e|`` for an absolute value (a substitution
reference in reST), indented formula blocks after a paragraph (a block quote whose uneven
indentation reST rejects), and numpydoc section headers with a remark in parentheses
(``Parameters (defaults: ...)``, which napoleon does not recognise). Before napoleon reads a
docstring, this hook

* escapes every ``|`` outside inline literals and literal blocks;
* turns an indented block that follows a paragraph into a literal block (shown as written);
* turns a paragraph whose formula continues on a more indented line (``= ...``, ``+ ...``)
  into a literal block (reST would read it as a definition list);
* turns a section header with a remark in parentheses into a rubric with the remark, so that
  its body is read as plain text rather than as numpydoc fields;
* joins the names of a field that documents several at once (``A, B, C : ndarray`` under
  Parameters or Attributes) without spaces, because Sphinx reads a field name with spaces as
  "type name" (``C`` of type ``A, B,``); a transform puts the spaces back on the page;
* gives a property or attribute whose docstring's first line holds a colon (``The true
  vehicle: the nominal model ...``) that line back after napoleon, which reads the text before
  such a colon as the type (``:type: The true vehicle``).

The docstrings themselves stay plain text, readable with ``help()``.
"""

from __future__ import annotations

import re

from docutils import nodes
from sphinx import addnodes
from sphinx.transforms.post_transforms import SphinxPostTransform

SECTIONS = ("Parameters", "Returns", "Yields", "Raises", "Attributes", "Examples", "Notes",
            "See Also", "Other Parameters", "Methods", "References", "Warns", "Warnings")
_HEADER = re.compile(r"^(\s*)(" + "|".join(SECTIONS) + r")\s*\((.*)\):?\s*$")
_UNDERLINE = re.compile(r"^\s*-{3,}\s*$")
_LIST_ITEM = re.compile(r"^\s*([*+-]|\d+[.)]|#\.|\(\w+\))\s")
_CONTINUATION = re.compile(r"^\s*[=+*/<>-]\s")


#: the numpydoc sections whose entries are fields ``name : type``, one per documented name
FIELD_SECTIONS = ("Parameters", "Other Parameters", "Attributes", "Keyword Arguments")
_NAMES = r"\**[A-Za-z_]\w*"
_MULTI_NAME = re.compile(rf"^(\s*)({_NAMES}(?:\s*,\s*{_NAMES})+)\s*(:.*)?$")
#: a single colon outside inline literals and roles (what napoleon splits an attribute's line on)
_CODE_OR_ROLE = re.compile(r"``[^`]*``|:\w+:`[^`]*`|`[^`]*`")
_SINGLE_COLON = re.compile(r"(?<!:):(?!:)")


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _escape_pipes(text: str, inside: bool) -> tuple[str, bool]:
    """``text`` with its pipes outside inline literals escaped, and whether a literal is still
    open at its end (an inline literal may continue on the next line)."""
    parts = text.split("``")
    for k in range(len(parts)):
        if not inside:
            parts[k] = re.sub(r"(?<!\\)\|", r"\\|", parts[k])
        if k < len(parts) - 1:
            inside = not inside
    return "``".join(parts), inside


def _section_headers(lines: list[str]) -> list[str]:
    out: list[str] = []
    skip = False
    for i, line in enumerate(lines):
        if skip:
            skip = False
            continue
        match = _HEADER.match(line)
        if match and i + 1 < len(lines) and _UNDERLINE.match(lines[i + 1]):
            pad, name, remark = match.groups()
            out += [f"{pad}.. rubric:: {name} ({remark})", ""]
            skip = True
            continue
        out.append(line)
    return out


def _continued_formulas(lines: list[str]) -> list[str]:
    out: list[str] = []
    start = 0  # index in ``out`` of the current paragraph's first line
    outer = None  # indentation of the last line before the current paragraph
    literal = None  # indentation of a line ending with "::" whose block is being read
    i = 0
    while i < len(lines):
        line = lines[i]
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if not line.strip():
            out.append(line)
            start = len(out)
            i += 1
            continue
        if literal is not None and _indent(line) <= literal:
            literal = None
        if start == len(out):  # the first line of a paragraph
            before = next((p for p in reversed(out) if p.strip()), None)
            outer = None if before is None else _indent(before)
        # a block quote (more indented than what precedes it) is left to _literal_blocks
        head = out[start] if start < len(out) else line
        quoted = outer is not None and _indent(head) > outer
        if (literal is None and not quoted and nxt.strip() and _indent(nxt) > _indent(line)
                and _CONTINUATION.match(nxt) and not line.rstrip().endswith("::")
                and not _LIST_ITEM.match(line)):
            pad = " " * _indent(out[start] if start < len(out) else line)
            paragraph = out[start:] + [line]
            while i + 1 < len(lines) and lines[i + 1].strip():
                i += 1
                paragraph.append(lines[i])
            out[start:] = [pad + "::", ""] + ["    " + p for p in paragraph]
            i += 1
            continue
        if literal is None and line.rstrip().endswith("::"):
            literal = _indent(line)
        out.append(line)
        i += 1
    return out


def _literal_blocks(lines: list[str]) -> list[str]:
    out: list[str] = []
    literal_indent = None  # indentation of the line that opened the current literal block
    previous = None  # last non-blank line outside a literal block
    blank_before = False
    doctest = False
    in_literal = False  # inside an inline literal that began on an earlier line
    for line in lines:
        if not line.strip():
            out.append(line)
            blank_before = True
            doctest = False
            in_literal = False
            continue
        indent = _indent(line)
        if literal_indent is not None:
            if indent > literal_indent:
                out.append(line)
                blank_before = False
                continue
            literal_indent = None
        if line.lstrip().startswith(">>>") or doctest:
            doctest = True
            out.append(line)
            blank_before = False
            previous = line
            continue
        if (previous is not None and blank_before and indent > _indent(previous)
                and not previous.rstrip().endswith("::") and not _LIST_ITEM.match(previous)
                and not _UNDERLINE.match(previous)):
            # a block quote after a paragraph: a plain-text formula, shown as written
            out[-1:] = ["", " " * _indent(previous) + "::", ""]
            literal_indent = _indent(previous)
            out.append(line)
            blank_before = False
            continue
        if line.rstrip().endswith("::"):
            out.append(line)
            literal_indent = indent
            previous = line
            blank_before = False
            continue
        escaped, in_literal = _escape_pipes(line, in_literal)
        out.append(escaped)
        previous = line
        blank_before = False
    return out


def _joined_names(lines: list[str]) -> list[str]:
    """Entries naming several fields under a field section, their names joined by bare commas."""
    out: list[str] = []
    section = None  # the field section being read, and its entries' indentation
    for i, line in enumerate(lines):
        following = lines[i + 1] if i + 1 < len(lines) else ""
        if _UNDERLINE.match(following) and line.strip():
            section = (line.strip(), _indent(line)) if line.strip() in FIELD_SECTIONS else None
            out.append(line)
            continue
        match = _MULTI_NAME.match(line)
        if section is not None and match and _indent(line) == section[1]:
            pad, names, rest = match.groups()
            joined = ",".join(n.strip() for n in names.split(","))
            out.append(pad + joined + (" " + rest if rest else ""))
            continue
        out.append(line)
    return out


def _text_before_colon(what: str, lines: list[str]) -> str | None:
    """What napoleon will take as the type of a property or attribute (None: nothing)."""
    if what not in ("attribute", "property", "data") or not lines:
        return None
    match = _SINGLE_COLON.search(_CODE_OR_ROLE.sub(lambda m: "x" * len(m.group()), lines[0]))
    return lines[0][:match.start()].strip() if match else None


#: the text before the colon of the first line, per (what, name), between the two hooks
_BEFORE_COLON: dict[tuple[str, str], str] = {}


def process(app, what, name, obj, options, lines):
    """``autodoc-process-docstring`` hook: rewrite ``lines`` in place (see the module docstring)."""
    lines[:] = _literal_blocks(_continued_formulas(_section_headers(_joined_names(list(lines)))))
    before = _text_before_colon(what, lines)
    if before:
        _BEFORE_COLON[(what, name)] = before


def restore_first_line(app, what, name, obj, options, lines):
    """After napoleon: a ``:type:`` taken from the first line goes back in front of the line."""
    before = _BEFORE_COLON.pop((what, name), None)
    if before is None or f":type: {before}" not in lines:
        return
    at = lines.index(f":type: {before}")
    del lines[at]
    if at > 0 and not lines[at - 1].strip():
        del lines[at - 1]
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        lines[:] = [f"{before}:"]
    else:
        lines[first] = f"{before}: {lines[first].lstrip()}"


class SpacedFieldNames(SphinxPostTransform):
    """Puts the space back after each comma of a field name that documents several names."""

    default_priority = 900

    def run(self, **kwargs) -> None:
        for field in self.document.findall(nodes.field_body):
            for strong in field.findall(addnodes.literal_strong):
                text = strong.astext()
                if "," in text and ", " not in text:
                    strong.replace(strong[0], nodes.Text(text.replace(",", ", ")))


def setup(app):
    # before napoleon (priority 500), which reads the section headers
    app.connect("autodoc-process-docstring", process, priority=100)
    app.connect("autodoc-process-docstring", restore_first_line, priority=600)
    app.add_post_transform(SpacedFieldNames)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
