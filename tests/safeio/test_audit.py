"""safeio.audit: off by default, one file per process (forked workers included), work done twice
found by its identity."""

from __future__ import annotations

import os

import pytest

from safeio import audit


def _run_line(**fields):
    base = {
        "controller": "pd",
        "params": "p",
        "nominal": "n",
        "scenario": "s",
        "log_every": 1,
        "stream": None,
        "cpu_s": 0.1,
    }
    return {**base, **fields}


def test_nothing_is_written_while_off(tmp_path, monkeypatch):
    monkeypatch.delenv(audit.ENV, raising=False)
    assert not audit.active()
    audit.record("run", **_run_line())
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setenv(audit.ENV, "  ")  # empty: off
    assert not audit.active()


def test_a_forked_worker_writes_its_own_file_under_its_stage_label(tmp_path, monkeypatch):
    monkeypatch.delenv(audit.ENV, raising=False)
    with audit.recording(tmp_path / "work") as folder:
        assert audit.active()
        with audit.label("paper runs"):
            audit.record("run", **_run_line())
            pid = os.fork()
            if pid == 0:  # the child: records and leaves at once
                audit.record("run", **_run_line(cpu_s=0.2))
                os._exit(0)
            os.waitpid(pid, 0)
        audit.record("design", kind="lqr", key="k", hit=False, solved=True, cpu_s=1.0)
    assert not audit.active()  # restored
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        [f"{os.getpid()}.jsonl", f"{pid}.jsonl"]
    )
    lines = audit.read(folder)
    assert sorted((l["event"], l["pid"], l["stage"]) for l in lines) == sorted(
        [
            ("run", os.getpid(), "paper runs"),
            ("design", os.getpid(), ""),
            ("run", pid, "paper runs"),
        ]
    )
    twice = audit.duplicates(lines, "run")
    assert list(twice) == [("run", "pd", "p", "n", "s", 1, None)]
    assert sorted(l["pid"] for l in twice[("run", "pd", "p", "n", "s", 1, None)]) == sorted(
        [os.getpid(), pid]
    )


def test_duplicates_tell_runs_apart_by_every_field_of_their_identity():
    lines = [
        _run_line(),
        _run_line(log_every=None),
        _run_line(stream="other"),
        _run_line(scenario="t"),
        _run_line(params="q"),
        _run_line(nominal="m"),
        _run_line(controller="esoft"),
    ]
    lines = [{"event": "run", **line} for line in lines]
    assert audit.duplicates(lines, "run") == {}
    again = {"event": "run", **_run_line(cpu_s=5.0)}
    assert audit.duplicates(lines + [again], "run") == {audit.identity(again): [lines[0], again]}


def test_designs_solved_twice_are_told_from_designs_read_twice():
    solved = {"event": "design", "kind": "regional", "key": "k1", "hit": False, "solved": True}
    read = {**solved, "hit": True, "solved": False}
    lines = [solved, read, read]
    assert len(audit.duplicates(lines, "design")) == 1
    assert audit.duplicates(lines, "design", where=lambda l: l["solved"]) == {}
    assert audit.duplicates(lines + [solved], "design", where=lambda l: l["solved"]) == {
        ("design", "regional", "k1"): [solved, solved]
    }


@pytest.mark.parametrize("value", ["text", {"b": 1, "a": [1.0, 2]}])
def test_digests_are_short_and_ignore_key_order(value):
    d = audit.digest(value)
    assert len(d) == 16 and int(d, 16) >= 0
    assert audit.digest({"a": [1.0, 2], "b": 1}) == audit.digest({"b": 1, "a": [1.0, 2]})
    assert audit.digest({"a": 1}) != audit.digest({"a": 2})
    assert audit.digest("text") != audit.digest('"text"')  # a string digested as it is
