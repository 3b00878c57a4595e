"""How pytest-xdist hands the test files to its workers (``--dist loadfile``, pyproject's addopts).

Two changes to its file-by-file scheduling, neither of which changes what a test runs:

* the docs tests (``tests/docs/``) are one work unit: they all read one site build, so a second
  worker handed one of their files would only wait, idle, for the first worker's build;
* the work units that take far longer than their number of tests suggests (:data:`LONG_FIRST`)
  are handed out first, and the rest in xdist's own order (most tests first), so that no long
  file starts last and runs alone while the other workers have finished.
"""

from __future__ import annotations

from collections import OrderedDict

import pytest
from xdist.scheduler import LoadFileScheduling

#: the docs tests' folder: one work unit
DOCS = "tests/docs/"

#: work units handed out first, longest first: the docs site build and the quick report fixture
#: (each one to two minutes of one worker at low load), then files of a few long runs each (the
#: designer in Chromium, the C export's compiled replays and SIL runs, the tuning families)
LONG_FIRST = (
    DOCS,
    "tests/workbench/test_report.py",
    "tests/workbench/test_export_c.py",
    "tests/workbench/test_designer.py",
    "tests/workbench/test_sil.py",
    "tests/analysis/test_tuning.py",
)


def work_unit(nodeid: str) -> str:
    """The work unit of a test: its file, or :data:`DOCS` for every docs test.

    Parameters
    ----------
    nodeid : str
        The test's pytest node id (``path/to/file.py::name[params]``).

    Returns
    -------
    str
        The file's path relative to the root folder, or :data:`DOCS`.
    """
    path = nodeid.split("::", 1)[0]
    return DOCS if path.startswith(DOCS) else path


def rank(unit: str) -> int:
    """The place of a work unit in :data:`LONG_FIRST`; every other unit after them.

    Parameters
    ----------
    unit : str
        A work unit, as :func:`work_unit` names it.

    Returns
    -------
    int
        Its index in :data:`LONG_FIRST`, or ``len(LONG_FIRST)``.
    """
    return LONG_FIRST.index(unit) if unit in LONG_FIRST else len(LONG_FIRST)


def long_first(queue: OrderedDict) -> None:
    """Reorder a queue of work units in place: :data:`LONG_FIRST`'s, then the others as they were.

    Parameters
    ----------
    queue : collections.OrderedDict
        xdist's work queue: work unit -> its tests.
    """
    for unit in sorted(queue, key=rank):  # a stable sort: xdist's order among equal ranks
        queue.move_to_end(unit)


class LongFirstFileScheduling(LoadFileScheduling):
    """xdist's file scheduling with the docs tests as one unit and the long units first."""

    ordered = False

    def _split_scope(self, nodeid):
        return work_unit(nodeid)

    def _assign_work_unit(self, node):
        if not self.ordered:  # the queue is complete at the first assignment
            self.ordered = True
            long_first(self.workqueue)
        super()._assign_work_unit(node)


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    """:class:`LongFirstFileScheduling` for ``--dist loadfile``; xdist's own for the others."""
    if config.getvalue("dist") != "loadfile":
        return None
    return LongFirstFileScheduling(config, log)
