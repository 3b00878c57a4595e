"""A record of the work a program does, per process, for finding work done twice.

Off unless the environment variable :data:`ENV` names a folder. While it does, every simulation
(:func:`analysis.runs.simulate_quietly`), every design step of the design cache
(:func:`lpv.cache.cached_build`: whether it solved LMIs or read a stored design) and every
controller construction (:func:`hmv.registry.make_controller`) appends one JSON line to
``<folder>/<pid>.jsonl``. Forked workers inherit the variable, so a parallel program's work is
recorded whole; each process writes its own file, one ``write`` per line.

Each line is ``{"event": ..., "pid": ..., "stage": ..., "cpu_s": ..., ...}``: ``stage`` is the
label of the study the work belongs to (:class:`label`; the report's schedule labels each stage,
and the shared pool carries a task's label to the worker that runs it), ``cpu_s`` the CPU time
of this process that the work took [s]. :func:`read` gathers a folder's lines and
:func:`duplicates` groups those that did the same work.

While off, the cost is one environment look-up per event (:func:`active`); callers compute
their digests only when it is on.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path

#: the environment variable naming the folder of the records; unset or empty: no record
ENV = "HMV_AUDIT_DIR"

_LOCAL = threading.local()


def active() -> bool:
    """Whether work is recorded (:data:`ENV` names a folder).

    Returns
    -------
    bool
    """
    return bool(os.environ.get(ENV, "").strip())


def digest(value) -> str:
    """SHA-256 (16 hex digits) of ``value``: a string as it is, anything else as sorted JSON
    (values JSON cannot hold by ``repr``).

    Parameters
    ----------
    value : str or JSON-like

    Returns
    -------
    str
    """
    text = value if isinstance(value, str) else json.dumps(value, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def current_label() -> str:
    """The calling thread's label (:class:`label`), or ``""``.

    Returns
    -------
    str
    """
    return getattr(_LOCAL, "label", "")


class label:
    """Context manager: work recorded in this thread inside the block belongs to ``name``.

    Parameters
    ----------
    name : str
        The study or stage; ``""`` leaves the enclosing label in place.
    """

    def __init__(self, name: str):
        self._name = str(name)
        self._saved = ""

    def __enter__(self):
        self._saved = current_label()
        if self._name:
            _LOCAL.label = self._name
        return self

    def __exit__(self, *exc):
        _LOCAL.label = self._saved
        return False


def record(event: str, **fields) -> None:
    """Append one line for ``event`` to this process's file, when recording is on.

    Parameters
    ----------
    event : str
        ``"run"``, ``"design"`` or ``"build"`` (module docstring).
    **fields
        JSON values describing the work (digests, flags, ``cpu_s``).
    """
    folder = os.environ.get(ENV, "").strip()
    if not folder:
        return
    line = json.dumps(
        {"event": event, "pid": os.getpid(), "stage": current_label(), **fields},
        sort_keys=True,
        default=repr,
    )
    path = Path(folder) / f"{os.getpid()}.jsonl"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | getattr(os, "O_CLOEXEC", 0), 0o644)
    try:
        os.write(fd, (line + "\n").encode())
    finally:
        os.close(fd)


@contextmanager
def recording(folder):
    """Context manager: record into ``folder`` (created) inside the block, in this process and
    in every process started from it meanwhile.

    Parameters
    ----------
    folder : str or pathlib.Path

    Yields
    ------
    pathlib.Path
        The folder.
    """
    path = Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    saved = os.environ.get(ENV)
    os.environ[ENV] = str(path)
    try:
        yield path
    finally:
        if saved is None:
            os.environ.pop(ENV, None)
        else:
            os.environ[ENV] = saved


def read(folder) -> list[dict]:
    """Every line recorded in ``folder``, file by file (by process id), in the order written.

    Parameters
    ----------
    folder : str or pathlib.Path

    Returns
    -------
    list of dict
    """
    out = []
    for path in sorted(Path(folder).glob("*.jsonl"), key=lambda p: int(p.stem)):
        out += [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return out


#: the fields that say which work a line did, by event (module docstring)
IDENTITY = {
    "run": ("controller", "params", "nominal", "scenario", "log_every", "stream"),
    "design": ("kind", "key"),
    "build": ("controller", "params", "nominal"),
}


def identity(line: dict) -> tuple:
    """What work ``line`` did: its event and the fields :data:`IDENTITY` names for it.

    Parameters
    ----------
    line : dict
        A recorded line.

    Returns
    -------
    tuple
    """
    return (line["event"],) + tuple(line.get(k) for k in IDENTITY[line["event"]])


def duplicates(lines, event: str, *, where=None) -> dict:
    """The work of ``event`` done more than once: ``{identity: [lines]}``.

    Parameters
    ----------
    lines : iterable of dict
        Recorded lines (:func:`read`).
    event : str
        ``"run"``, ``"design"`` or ``"build"``.
    where : callable, optional
        Only the lines for which ``where(line)`` is true (for instance the designs that solved).

    Returns
    -------
    dict
        Each identity done twice or more, with every line that did it.
    """
    groups = defaultdict(list)
    for line in lines:
        if line["event"] == event and (where is None or where(line)):
            groups[identity(line)].append(line)
    return {k: v for k, v in groups.items() if len(v) > 1}
