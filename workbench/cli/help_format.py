"""How every parser of the command line prints its help: defaults shown, examples kept as written.

Each sub-command's parser gets a description (what it computes) and an epilog made by
:func:`examples` (command lines a user can paste, each with one line saying what it shows). The
formatter keeps both as written and adds ``(default: ...)`` to an option's help text unless the
text already states its default, or the option has none (``None``, a flag that is off).
"""

from __future__ import annotations

import argparse

__all__ = ["HelpFormatter", "examples", "names"]


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Descriptions and epilogs printed as written; each option's default appended to its help.

    A default of ``None`` or ``False`` (an option the user may leave out, a flag) is not printed,
    nor is one the help text already names (it contains the word "default").
    """

    def _get_help_string(self, action):
        text = action.help or ""
        if (
            "default" in text
            or not action.option_strings
            or action.default is argparse.SUPPRESS
            or action.default is None
            or action.default is False
        ):
            return text
        return f"{text} (default: %(default)s)"


def examples(*items: tuple[str, str]) -> str:
    """An epilog listing example command lines, each followed by what it shows.

    Parameters
    ----------
    *items : tuple of (str, str)
        Pairs of a command line and a one-line explanation.

    Returns
    -------
    str
        The text ``examples:`` followed by each command, indented, and its explanation below it.
    """
    lines = ["examples:"]
    for command, meaning in items:
        lines += [f"  {command}", f"      {meaning}"]
    return "\n".join(lines)


def names(choices) -> str:
    """The names of ``choices`` joined by commas, for a help text.

    Parameters
    ----------
    choices : iterable of str
        The names, for example the keys of a registry.

    Returns
    -------
    str
        ``"a, b, c"``.
    """
    return ", ".join(choices)
