"""The command line's own argparse parsers, as the command-line reference documents them.

:func:`build_parser` returns :func:`workbench.cli.build_parser`'s parser, and
:func:`build_report_parser` :func:`workbench.report.__main__.build_parser`'s, with every help text,
description and epilog made safe for reStructuredText (``|s|`` is an absolute value in a help
text, a substitution in reST); options, defaults and choices are those of the code.
"""

from __future__ import annotations

import argparse

from workbench.cli import build_parser as _workbench_parser
from workbench.report.__main__ import build_parser as _report_parser


def _escape(text):
    return text.replace("|", "\\|") if isinstance(text, str) else text


def _walk(parser: argparse.ArgumentParser, seen: set) -> None:
    if id(parser) in seen:
        return
    seen.add(id(parser))
    parser.description = _escape(parser.description)
    parser.epilog = _escape(parser.epilog)
    for action in parser._actions:
        action.help = _escape(action.help)
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                choice.help = _escape(choice.help)
            for sub in action.choices.values():
                _walk(sub, seen)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m workbench``, its texts escaped for reST."""
    parser = _workbench_parser()
    _walk(parser, set())
    return parser


def build_report_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m workbench.report``, its texts escaped for reST."""
    parser = _report_parser()
    _walk(parser, set())
    return parser
