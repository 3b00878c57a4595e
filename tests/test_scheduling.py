"""The order in which the suite's test files are handed to the xdist workers (tests/conftest.py)."""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

from tests.conftest import DOCS, LONG_FIRST, long_first, work_unit

ROOT = Path(__file__).resolve().parents[1]


def test_every_long_unit_is_a_test_file_or_folder_of_the_suite():
    # a renamed or removed file would otherwise drop out of the order without a word
    for unit in LONG_FIRST:
        assert (ROOT / unit).exists(), unit
        assert unit.startswith("tests/") and unit.endswith((".py", "/")), unit


def test_the_docs_tests_are_one_unit_and_every_other_test_its_files():
    assert work_unit("tests/docs/test_offline.py::test_a") == DOCS
    assert work_unit("tests/docs/test_api_shapes.py::test_b[x::y]") == DOCS
    assert work_unit("tests/lpv/test_lmi.py::test_c[tests/docs/]") == "tests/lpv/test_lmi.py"
    assert work_unit("tests/test_lint.py::Class::test_d") == "tests/test_lint.py"


def test_long_units_go_first_and_the_others_keep_their_order():
    others = ["tests/safeio/test_a.py", "tests/lpv/test_b.py", "tests/hmv/test_c.py"]
    queue = OrderedDict(
        (unit, {}) for unit in [others[0], LONG_FIRST[2], others[1], DOCS, others[2], LONG_FIRST[1]]
    )
    long_first(queue)
    assert list(queue) == [DOCS, LONG_FIRST[1], LONG_FIRST[2], *others]
