"""Paired measurements of two source trees of the workbench, each in new processes.

The benchmarks that compare a change against a ``--base`` tree (``bench_lmi_sequence.py``,
``bench_of_rate.py``) share this: a task is a Python source run with ``python -c`` in a new
process whose ``PYTHONPATH`` and working directory are the tree, with the design cache off, and
which prints its figures as one JSON line last. Rounds alternate the order of the two trees, so
each pair of measurements is taken seconds apart and sees nearly the same load.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load_average() -> str:
    """The 1, 5 and 15 minute load averages, as text."""
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def base_tree_problem(base: Path | None) -> str | None:
    """Why ``--base`` is not a workbench source tree (one line), or None when it is or is absent.

    Parameters
    ----------
    base : pathlib.Path or None
        The ``--base`` argument.

    Returns
    -------
    str or None
        The message for the command line's exit 2.
    """
    if base is not None and not (base / "lpv").is_dir():
        return f"--base: must be a source tree of the workbench (no lpv/ in {base})"
    return None


def trees_of(base: Path | None) -> dict:
    """``{"new": this tree}``, with ``"base"`` first when a base tree is given."""
    return {"new": ROOT} if base is None else {"base": base.resolve(), "new": ROOT}


def run_in_tree(tree: Path, source: str, *arguments: str) -> dict:
    """The figures a new process on ``tree`` prints running ``source`` (its last line, JSON).

    Parameters
    ----------
    tree : pathlib.Path
        The source tree imported (``PYTHONPATH``) and the working directory.
    source : str
        The Python source, run with ``python -c``; it prints one JSON object last.
    *arguments : str
        Its command-line arguments (``sys.argv[1:]``).

    Returns
    -------
    dict
        The printed figures.

    Raises
    ------
    SystemExit
        When the process fails, with its error output.
    """
    env = dict(os.environ, PYTHONPATH=str(tree), HMV_LPV_CACHE="0", MPLBACKEND="Agg")
    done = subprocess.run(
        [sys.executable, "-c", source, *arguments],
        cwd=tree,
        check=False,
        env=env,
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(arguments)} on {tree} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def paired_rounds(trees: dict, rounds: int, measure) -> list[dict]:
    """``rounds`` rounds of ``measure(tree)`` on every tree, the order alternating between rounds.

    Parameters
    ----------
    trees : dict
        ``{side: tree}`` (:func:`trees_of`).
    rounds : int
        Rounds [-].
    measure : callable
        ``measure(tree) -> dict`` of figures.

    Returns
    -------
    list of dict
        One ``{side: figures}`` per round.
    """
    rows = []
    for round_ in range(rounds):
        order = list(trees) if round_ % 2 == 0 else list(trees)[::-1]
        rows.append({side: measure(trees[side]) for side in order})
    return rows
