"""Golden references of the workbench's outputs, compared as numbers with stated tolerances.

Three outputs are recorded in ``tests/data/`` and compared by ``tests/test_golden.py``:

* every logged signal of the paper scenario run of each registered controller (``pd``, ``ptadp``,
  ``esoft``, ``lpv_ref9``, ``lqr``) and its time grid: ``golden_signals.npz``;
* the ``lpv design --json`` output of the default ref [9] design: ``golden_design.json``;
* a seeded serial study table (Monte Carlo of the default uncertainty, 3 runs, ``pd`` and
  ``lqr``): ``golden_study.json``.

Tolerances
----------
Signals, ``RTOL_SIGNAL = 1e-9``, relative to each signal's own scale: sample ``k`` of signal ``x``
passes when ``|x_k - ref_k| <= rtol * S + ATOL_SIGNAL`` with ``S = max_k |ref_k|`` (the
signal's largest magnitude over the run, in its own unit) and ``ATOL_SIGNAL = 1e-12`` in that unit
(so a signal that is zero throughout must stay within 1e-12 of zero). ``rtol`` is
``RTOL_SIGNAL`` for every controller but those whose gains an LMI solver designs
(:data:`LMI_DESIGNED`, ``lpv_ref9``), whose signals are held to the certificates' ``RTOL_METRIC =
1e-8``: an interior-point solution is reproducible only to about 1e-10 of the gains' scale across
library versions, and the ref [9] controller's integral states amplify that (measured with the
lowest declared versions: ``lpv_ref9``'s ``xc.xi_psi`` moved by 3.1e-9 of its scale, every other
signal of every controller by less than 1e-9; see below). The reference does not keep
all 20001 samples of the ~420 signals (it would be ~30 MB); it keeps what the criterion implies and
can be checked against, each a necessary condition of it:

* every ``STRIDE``-th sample, checked with the criterion itself;
* the sum of each block of ``STRIDE`` consecutive samples, within ``n * tol`` for a block of
  ``n`` samples (``tol`` the per-sample bound above). A sample anywhere that moves by ``d`` moves
  its block's sum by ``d``: a relative change of 1e-6 of a sample whose magnitude is at least
  ``STRIDE * rtol / 1e-6`` of ``S`` (5 %; 50 % for ``lpv_ref9``) is caught. (A relative
  change of 1e-6 of a sample below 0.1 % of ``S`` is within the criterion itself.);
* the full-length sum (within ``N * tol``), sum of squares (within ``N * tol * (2 S + tol)``)
  and largest magnitude (within ``tol``), and the number of samples (exactly).

Certificates and metrics, ``RTOL_METRIC = 1e-8``: the design JSON is compared recursively, the
same keys in every mapping, lists of the same length, strings, integers, booleans and ``None``
exactly; a number in a list of numbers (a matrix, a grid, a trajectory) within
``RTOL_METRIC * max|ref list| + ATOL_METRIC``, a lone number within
``RTOL_METRIC * |ref| + ATOL_METRIC``, with ``ATOL_METRIC = 1e-12``. The one exception is a
solver's ``residual`` (the largest relative violation of an LMI, the solver's own rounding, about
5e-11 to 1e-10 here, which moved by 40 % between library versions): it is compared within
``ATOL_RESIDUAL = 1e-9`` absolute, a thousandth of the 1e-6 that certification requires
(``lpv.synthesis.lmi.RESIDUAL_TOL``). The study table's text and
integer columns compare exactly and each float column within
``RTOL_METRIC * max|ref column| + ATOL_METRIC``; NaN and infinities must be where they were.
Volatile fields are left out before anything is recorded or compared: the design cache's record
(``cache``: key, path, hit) and ``from_cache``, and every key or column that is a wall time (a name
ending in ``time_s``, :data:`TIME_KEYS`).

What the tolerances absorb
--------------------------
The designs (``lpv_ref9``, ``lqr``) solve Riccati equations and LMIs whose linear-algebra kernels
differ between processors and library builds in their last bits, and an interior-point solver
amplifies those into its iterates. Measured against references written with the newest
versions (numpy 2.4, scipy 1.17, cvxpy 1.9, clarabel 0.11, numba 0.68), a run with the lowest
declared versions (``.ci/minimum-versions.txt``: numpy 2.0, scipy 1.13, cvxpy 1.5.2, clarabel
0.10, numba 0.60): ``pd``, ``ptadp``, ``esoft`` and ``lqr`` gave the same bits, the LMI gains moved
by about 1e-10 of their scale (decay and H-infinity level by 2e-11), ``lpv_ref9``'s signals by up
to 3.1e-9 of their scale (a third of its 1e-8), the residuals by up to 3e-11, the study table
not at all. One BLAS thread (``OPENBLAS_NUM_THREADS=1``) changed nothing. The chattering
``sign()`` law of ``ptadp`` would turn a last-bit change of its sliding variable into a whole
switching step; its run gave the same bits in every case, so no tolerance is spent on it.
Bit-identity is promised only on one machine: the same seed, workers and backend give the
same bits, which ``tests/nonlinear/test_determinism.py`` and ``tests/analysis/test_study.py`` check
within one machine, never against a stored digest.

An issue that changes outputs on purpose regenerates the references,
``python -m tests.golden --write``, and says why in its commit.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import sys
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "data"
SIGNALS = DATA / "golden_signals.npz"
DESIGN = DATA / "golden_design.json"
STUDY = DATA / "golden_study.json"

PAPER_CONTROLLERS = ("pd", "ptadp", "esoft", "lpv_ref9", "lqr")
RTOL_SIGNAL = 1e-9
ATOL_SIGNAL = 1e-12
RTOL_METRIC = 1e-8
ATOL_METRIC = 1e-12
ATOL_RESIDUAL = 1e-9
#: the keys of the design JSON that hold a solver's residual, compared within ATOL_RESIDUAL
RESIDUAL_KEYS = {"residual"}
#: the controllers whose gains an LMI solver designs: their signals are held to RTOL_METRIC
LMI_DESIGNED = {"lpv_ref9"}
#: the subsampling stride of the stored samples and the length of a summed block [samples]
STRIDE = 50
#: keys that record how long something took, not what it computed (any key ending in time_s is too)
TIME_KEYS = {"time_s", "wall_time_s", "solve_time_s", "setup_time_s", "solve_s", "compile_s",
             "times_s", "timings_s", "verify_time_s"}
#: keys that record where and whether a result came from the design cache, not what it is
CACHE_KEYS = {"cache", "from_cache"}


# --- signals ---------------------------------------------------------------------------------

def signal_summary(x: np.ndarray) -> dict[str, np.ndarray]:
    """The stored reference of one signal: strided samples, block sums and full-length summaries."""
    x = np.asarray(x, dtype=np.float64)
    n = x.size
    starts = np.arange(0, n, STRIDE)
    return {"samples": x[::STRIDE].copy(), "block_sums": np.add.reduceat(x, starts) if n else x[:0],
            "summary": np.array([n, x.sum(), np.dot(x, x), np.abs(x).max() if n else 0.0])}


def compare_signal(name: str, x: np.ndarray, ref: dict[str, np.ndarray],
                   rtol: float = RTOL_SIGNAL) -> list[str]:
    """Where ``x`` violates the signal criterion against its stored reference ``ref``.

    An empty list: it passes. ``rtol`` is relative to the signal's scale (the module docstring).
    """
    x = np.asarray(x, dtype=np.float64)
    n_ref, sum_ref, sq_ref, scale = (float(v) for v in ref["summary"])
    if x.size != int(n_ref):
        return [f"{name}: {x.size} samples, reference {int(n_ref)}"]
    if not np.all(np.isfinite(x)):
        return [f"{name}: not finite at sample {int(np.flatnonzero(~np.isfinite(x))[0])}"]
    tol = rtol * scale + ATOL_SIGNAL
    failures = []
    sample_err = np.abs(x[::STRIDE] - ref["samples"])
    if sample_err.max(initial=0.0) > tol:
        k = int(np.argmax(sample_err)) * STRIDE
        failures.append(f"{name}[{k}]: off by {sample_err.max():.3g} > {tol:.3g}")
    starts = np.arange(0, x.size, STRIDE)
    lengths = np.diff(np.append(starts, x.size))
    block_err = np.abs(np.add.reduceat(x, starts) - ref["block_sums"]) if x.size else np.zeros(0)
    if np.any(block_err > lengths * tol):
        b = int(np.argmax(block_err / (lengths * tol)))
        failures.append(f"{name}: sum of samples {starts[b]}-{starts[b] + lengths[b] - 1} off by "
                        f"{block_err[b]:.3g} > {lengths[b] * tol:.3g}")
    n = x.size
    for what, now, was, bound in (("sum", x.sum(), sum_ref, n * tol),
                                  ("sum of squares", np.dot(x, x), sq_ref,
                                   n * tol * (2 * scale + tol)),
                                  ("max |x|", np.abs(x).max(initial=0.0), scale, tol)):
        if abs(now - was) > bound:
            failures.append(f"{name}: {what} off by {abs(now - was):.3g} > {bound:.3g}")
    return failures


def paper_runs(**gains) -> dict:
    """``{controller: SimResult}`` of the paper scenario; ``gains`` override controllers' defaults.

    ``gains`` maps a controller name to its keyword parameters (``{"pd": {"k_p": 4.0}}``).
    """
    from hmv.registry import make_controller
    from nonlinear.scenario import paper
    from nonlinear.simulator import simulate

    scenario = paper()
    return {name: simulate(scenario, make_controller(name, scenario.vehicle, **gains.get(name, {})))
            for name in PAPER_CONTROLLERS}


def run_signals(result) -> dict[str, np.ndarray]:
    """The signals of one run that are compared: its time grid ``t`` and every logged signal."""
    return {"t": np.asarray(result.t), **{s: np.asarray(result[s]) for s in result.names}}


def record_signals(runs: dict) -> dict[str, np.ndarray]:
    """The flat array mapping stored in ``golden_signals.npz``: ``controller/signal/part``."""
    out = {}
    for controller, result in runs.items():
        for signal, x in run_signals(result).items():
            for part, value in signal_summary(x).items():
                out[f"{controller}/{signal}/{part}"] = value
    return out


def load_signals(path: Path = SIGNALS) -> dict[str, dict[str, dict[str, np.ndarray]]]:
    """``{controller: {signal: {part: array}}}`` from the stored file."""
    out: dict = {}
    with np.load(path) as stored:
        for key in stored.files:
            controller, signal, part = key.split("/")
            out.setdefault(controller, {}).setdefault(signal, {})[part] = stored[key]
    return out


def compare_run(controller: str, signals: dict[str, np.ndarray], reference: dict) -> list[str]:
    """Every violation of one controller's signals against its reference (missing or extra too)."""
    failures = [f"{controller}: signal {s} missing" for s in sorted(set(reference) - set(signals))]
    failures += [f"{controller}: signal {s} not in the reference"
                 for s in sorted(set(signals) - set(reference))]
    rtol = RTOL_METRIC if controller in LMI_DESIGNED else RTOL_SIGNAL
    for signal in sorted(set(signals) & set(reference)):
        failures += compare_signal(f"{controller}.{signal}", signals[signal], reference[signal],
                                   rtol)
    return failures


# --- design JSON and study table -------------------------------------------------------------

def strip_volatile(value):
    """``value`` without the wall times and the design cache's record, recursively."""
    if isinstance(value, dict):
        return {k: strip_volatile(v) for k, v in value.items()
                if k not in TIME_KEYS and not k.endswith("time_s") and k not in CACHE_KEYS}
    if isinstance(value, list):
        return [strip_volatile(v) for v in value]
    return value


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _flat_numbers(value) -> list | None:
    """The numbers of a (nested) list of numbers in order, or None if it holds anything else."""
    if _is_number(value):
        return [value]
    if isinstance(value, list):
        out = []
        for v in value:
            inner = _flat_numbers(v)
            if inner is None:
                return None
            out += inner
        return out
    return None


def _shape(value):
    return [len(value)] + [_shape(v) for v in value] if isinstance(value, list) else None


def _close(now, ref, scale: float) -> bool:
    if isinstance(ref, int) or isinstance(now, int):
        return type(now) is type(ref) and now == ref
    if math.isnan(ref) or math.isinf(ref):
        return (math.isnan(now) and math.isnan(ref)) or now == ref
    return math.isfinite(now) and abs(now - ref) <= RTOL_METRIC * scale + ATOL_METRIC


def compare_json(now, ref, path: str = "$") -> list[str]:
    """Every difference of ``now`` from ``ref`` beyond the metric criterion (empty: the same)."""
    if isinstance(ref, dict):
        if not isinstance(now, dict):
            return [f"{path}: {type(now).__name__}, reference a mapping"]
        failures = [f"{path}.{k}: missing" for k in sorted(set(ref) - set(now))]
        failures += [f"{path}.{k}: not in the reference" for k in sorted(set(now) - set(ref))]
        for k in sorted(set(ref) & set(now)):
            if k in RESIDUAL_KEYS and _is_number(ref[k]) and _is_number(now[k]):
                if not abs(now[k] - ref[k]) <= ATOL_RESIDUAL:
                    failures.append(f"{path}.{k}: {now[k]!r}, reference {ref[k]!r} "
                                    f"(> {ATOL_RESIDUAL:g} apart)")
                continue
            failures += compare_json(now[k], ref[k], f"{path}.{k}")
        return failures
    numbers = _flat_numbers(ref) if isinstance(ref, list) else None
    if numbers is not None and ref:
        if _shape(now) != _shape(ref) or _flat_numbers(now) is None:
            return [f"{path}: shape or type differs from the reference"]
        mags = [abs(v) for v in numbers if math.isfinite(v)]
        scale = max(mags, default=0.0)
        pairs = zip(_flat_numbers(now), numbers)
        bad = [i for i, (a, b) in enumerate(pairs) if not _close(a, b, scale)]
        if bad:
            return [f"{path}: {len(bad)} of {len(numbers)} numbers differ "
                    f"(first at flat index {bad[0]})"]
        return []
    if isinstance(ref, list):
        if not isinstance(now, list) or len(now) != len(ref):
            return [f"{path}: not a list of {len(ref)}"]
        return [f for i, (a, b) in enumerate(zip(now, ref))
                for f in compare_json(a, b, f"{path}[{i}]")]
    if isinstance(ref, float) and _is_number(now):
        return [] if _close(now, ref, abs(ref) if math.isfinite(ref) else 0.0) \
            else [f"{path}: {now!r}, reference {ref!r}"]
    if type(now) is not type(ref) or now != ref:
        return [f"{path}: {now!r}, reference {ref!r}"]
    return []


def design_json() -> dict:
    """The ``lpv design --json`` output of the default design, its volatile fields left out."""
    from workbench.cli import main

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = main(["lpv", "design", "--json"])
    if status != 0:
        raise RuntimeError(f"lpv design --json exited {status}")
    return strip_volatile(json.loads(buffer.getvalue()))


def study_table() -> dict:
    """The seeded study table, ``{"columns": [...], "data": {column: values}}``, no wall times."""
    from analysis.study import DEFAULT_UNCERTAINTY, make_study, run_study

    study = make_study("paper", ("pd", "lqr"), distributions=DEFAULT_UNCERTAINTY, runs=3, seed=7)
    table = run_study(study, backend="serial", progress=False)
    columns = [str(c) for c in table.columns if not str(c).endswith("time_s")]
    return {"columns": columns, "data": {c: table[c].tolist() for c in columns}}


def compare_table(now: dict, ref: dict) -> list[str]:
    """Every difference of a study table from the reference: columns and values (per column)."""
    if now["columns"] != ref["columns"]:
        return [f"columns differ: {sorted(set(now['columns']) ^ set(ref['columns']))}"]
    return [f for c in ref["columns"] for f in compare_json(now["data"][c], ref["data"][c], c)]


def write() -> None:
    """Regenerate the three reference files from this machine's outputs."""
    DATA.mkdir(exist_ok=True)
    np.savez_compressed(SIGNALS, **record_signals(paper_runs()))
    DESIGN.write_text(json.dumps(design_json(), indent=0, sort_keys=True) + "\n")
    STUDY.write_text(json.dumps(study_table(), indent=0) + "\n")
    for path in (SIGNALS, DESIGN, STUDY):
        print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m tests.golden --write")
    write()
