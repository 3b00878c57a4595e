"""Golden digests of the workbench's outputs, for refactorings that must not change a bit.

Three kinds of output are digested (SHA-256):

* every logged signal of the paper scenario run of each registered controller (``pd``,
  ``ptadp``, ``esoft``, ``lpv_ref9``, ``lqr``), the raw float64 bytes;
* the ``lpv design --json`` output for the default ref [9] design;
* a seeded serial study table (Monte Carlo of the default uncertainty, 3 runs, ``pd`` and ``lqr``).

Wall-clock times are left out of every digest, and so is the design cache's record (its key and
path are digests of the sources, which a refactoring changes by definition). ``tests/data/golden.json`` holds the digests;
``tests/test_golden.py`` compares. An issue that changes outputs on purpose regenerates the file,
``python -m tests.golden --write``, and says why in its commit.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import sys
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).resolve().parent / "data" / "golden.json"
PAPER_CONTROLLERS = ("pd", "ptadp", "esoft", "lpv_ref9", "lqr")
#: keys that record how long something took, not what it computed
TIME_KEYS = {"time_s", "wall_time_s", "solve_time_s", "setup_time_s", "solve_s", "compile_s", "times_s",
             "timings_s", "verify_time_s"}


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _strip_times(value):
    if isinstance(value, dict):
        return {k: _strip_times(v) for k, v in value.items()
                if k not in TIME_KEYS and not k.endswith("time_s") and k != "cache"}
    if isinstance(value, list):
        return [_strip_times(v) for v in value]
    return value


def paper_run_digests() -> dict:
    from hmv.registry import make_controller
    from nonlinear.scenario import paper
    from nonlinear.simulator import simulate

    scenario = paper()
    out = {}
    for name in PAPER_CONTROLLERS:
        result = simulate(scenario, make_controller(name, scenario.vehicle))
        out[name] = {"t": _sha(np.ascontiguousarray(result.t).tobytes())}
        out[name].update({s: _sha(np.ascontiguousarray(result[s]).tobytes()) for s in result.names})
    return out


def design_json_digest() -> str:
    from workbench.cli import main

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = main(["lpv", "design", "--json"])
    assert status == 0
    design = _strip_times(json.loads(buffer.getvalue()))
    return _sha(json.dumps(design, sort_keys=True).encode())


def study_table_digest() -> str:
    from analysis.study import DEFAULT_UNCERTAINTY, make_study, run_study

    study = make_study("paper", ("pd", "lqr"), distributions=DEFAULT_UNCERTAINTY, runs=3, seed=7)
    table = run_study(study, backend="serial", progress=False)
    columns = [c for c in table.columns if not c.endswith("time_s")]
    return _sha(table[columns].to_csv(index=False, float_format="%.17g").encode())


def digests() -> dict:
    return {"paper_runs": paper_run_digests(), "design_json": design_json_digest(),
            "study_table": study_table_digest()}


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m tests.golden --write")
    GOLDEN.write_text(json.dumps(digests(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}")
