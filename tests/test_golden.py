"""The outputs of the paper runs, the default design JSON and a seeded study table are unchanged.

Refactorings must leave every bit of them as it was; ``tests/golden.py`` says what is digested
and how to regenerate the digests when an output changes on purpose.
"""

from __future__ import annotations

import json

import pytest

from tests import golden


@pytest.fixture(scope="module")
def recorded():
    return json.loads(golden.GOLDEN.read_text())


def test_paper_runs_are_bit_identical(recorded):
    now = golden.paper_run_digests()
    assert sorted(now) == sorted(recorded["paper_runs"])
    for controller, signals in recorded["paper_runs"].items():
        changed = sorted(s for s, digest in signals.items() if now[controller].get(s) != digest)
        assert changed == [], f"{controller}: {changed}"


def test_default_design_json_is_unchanged(recorded):
    assert golden.design_json_digest() == recorded["design_json"]


def test_seeded_study_table_is_unchanged(recorded):
    assert golden.study_table_digest() == recorded["study_table"]
