"""The C99 export: the generated text, the strict compile, and the replay drift test.

The replay test feeds the exported C, sample by sample, exactly what the Python controller saw
in a logged paper run (with the idealised and with the realistic flight computer) and compares
commands, logged signals, state derivatives and next states at every sample. That the inputs
are the ones the controller saw is itself checked: the Python controller fed them reproduces the
logged command to the last bit. That the check catches drift is shown on a law whose one
coefficient is changed in Python.
"""

from __future__ import annotations

import ctypes
import importlib.util
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nonlinear._offsets as offsets
from hmv.registry import make_controller
from lpv.controllers import lti_adapter as lti_module
from nonlinear.compiled_params import flat_values, is_record
from nonlinear.controllers import pd as pd_module
from nonlinear.scenario import SCENARIOS
from safeio.errors import ConfigError
from tests.lpv.lti_examples import lqg_systems, lqr_gains
from workbench.export_c.build import (
    BUILD_FLAGS,
    STRICT_FLAGS,
    CompiledController,
    compile_library,
    find_compiler,
)
from workbench.export_c.c_helpers import helper_source
from workbench.export_c.c_text import c_double
from workbench.export_c.export import EXPORTS, exported_files, single_precision_files
from workbench.export_c.replay import logged_inputs, relative_difference, replay
from workbench.export_c.single import adapter_source

needs_compiler = pytest.mark.skipif(
    find_compiler() is None, reason="no C compiler on this machine (set CC)"
)
PAPER = ("paper", "paper_realistic")


@pytest.fixture(scope="module")
def controllers():
    # the LTI adapters have no default design: the lqr schedule's gains, and an observer-based
    # LQG per region (tests/lpv/lti_examples.py), each flying the paper scenario
    vehicle = SCENARIOS["paper"]().vehicle
    built = {name: make_controller(name, vehicle) for name in EXPORTS if not name.startswith("lti")}
    built["lti_gains"], built["lti_systems"] = lqr_gains(built["lqr"]), lqg_systems(built["lqr"])
    assert set(built) == set(EXPORTS)
    return built


# --- the generated text ---------------------------------------------------------------------------
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_a_c_literal_reads_back_the_same_double(value):
    text = c_double(value)
    assert float(text) == value and math.copysign(1.0, float(text)) == math.copysign(1.0, value)
    assert "." in text or "e" in text  # a double literal, never an int one


def test_infinity_is_the_math_h_macro_and_nan_is_refused():
    assert (c_double(math.inf), c_double(-math.inf)) == ("INFINITY", "-INFINITY")
    with pytest.raises(ConfigError, match="export.value"):
        c_double(math.nan)


def _defines(text: str) -> dict[str, str]:
    return dict(re.findall(r"^#define (\w+) (\S+)", text, flags=re.MULTILINE))


def _table(text: str, name: str) -> np.ndarray:
    body = text.split(f"{name}[")[1].split("};")[0].split("{", 1)[1]
    entries = [line.split(",")[0].strip() for line in body.strip().splitlines()]
    return np.array(
        [
            math.inf if e == "INFINITY" else -math.inf if e == "-INFINITY" else float(e)
            for e in entries
        ]
    )


@pytest.mark.parametrize("name", list(EXPORTS))
def test_the_parameter_header_holds_the_compiled_codes_offsets_and_values(controllers, name):
    controller = controllers[name]
    header = exported_files(controller)[f"{name}_params.h"]
    defines = _defines(header)
    owner = {
        "pd": "PD",
        "lqr": "LPV",
        "lpv_ref9": "LPV",
        "pdlf": "LPV",
        "ptadp": "PTADP",
        "esoft": "ESOFT",
        "lti_gains": "LPV",
        "lti_systems": "LPV",
        "lpv_of": "LPV",
    }[name]
    expected = {
        k: v
        for k, v in vars(offsets).items()
        if isinstance(v, int) and k.startswith(f"{owner}_") and not k.startswith(f"{owner}_C_")
    }
    for key, value in expected.items():
        local = key[len(owner) + 1 :]
        if local == "NXC":  # the states the law uses (PT-ADP's variants declare more)
            value = controller.n_states
        elif local.startswith("X_") and value >= controller.n_states:
            assert f"HMV_{name.upper()}_{local}" not in defines
            continue
        assert int(defines[f"HMV_{name.upper()}_{local}"]) == value, key
    for key in (
        "Y_OM",
        "Y_W",
        "Y_D1",
        "Y_OMC",
        "Y_DOMC",
        "Y_DDOMC",
        "NY",
        "P_JF",
        "P_ON_GRAV",
        "NP",
    ):
        assert int(defines[f"HMV_{key}"]) == getattr(offsets, key)
    packed = controller.pack()
    flat = flat_values(packed) if is_record(packed) else packed
    assert np.array_equal(_table(header, f"hmv_{name}_pc"), flat)
    assert np.array_equal(_table(header, f"hmv_{name}_pn"), controller.nominal.pack())
    if name == "pd":
        assert int(defines["HMV_PD_C_K_D"]) == 1  # k_d, the second field of PD.Params
        assert int(defines["HMV_PD_C_FEEDBACK_LINEARISATION"]) == 2
        assert "k_p [1/s^2]" in header  # the unit from the parameter's declaration
    if name == "ptadp":  # a derived value's unit, from its description in the record
        assert "lowpass_rate [1/s]" in header and "p_a [-]" in header


@pytest.mark.parametrize("name", list(EXPORTS))
def test_the_code_uses_only_math_and_stdint_and_allocates_nothing(controllers, name):
    files = exported_files(controllers[name])
    text = "\n".join(files.values())
    includes = set(re.findall(r"#include (\S+)", text))
    assert includes == {"<math.h>", "<stdint.h>", f'"{name}.h"', f'"{name}_params.h"'}
    assert not re.search(r"\b(malloc|calloc|realloc|free|alloca)\b", text)
    for line in text.splitlines():  # file scope: functions and constant tables only
        if line.startswith("static ") and "(" not in line:
            assert line.startswith("static const "), line


@needs_compiler
@pytest.mark.parametrize("name", list(EXPORTS))
def test_the_exported_code_compiles_warning_free_under_the_strict_flags(
    controllers, name, tmp_path
):
    for file, text in exported_files(controllers[name]).items():
        (tmp_path / file).write_text(text)
    done = subprocess.run(
        [
            find_compiler(),
            *STRICT_FLAGS,
            "-c",
            "-o",
            str(tmp_path / "x.o"),
            str(tmp_path / f"{name}.c"),
        ],
        check=False,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0 and done.stderr == "", done.stderr


@needs_compiler
@pytest.mark.parametrize("name", list(EXPORTS))
def test_the_c_writes_only_within_the_declared_sizes(controllers, name):
    _assert_writes_within_the_declared_sizes(controllers[name])


def _assert_writes_within_the_declared_sizes(controller):
    # canaries (NaN) after every output buffer, on random measurements and states: a C that
    # writes past n_states or n_signals (the packing of a law's variants is longer) is caught
    compiled = CompiledController(controller)
    n_x, n_s, pad = controller.n_states, controller.n_signals, 8
    rng = np.random.default_rng(3)
    for _ in range(50):
        y = rng.normal(size=offsets.NY) * 0.1
        y[offsets.Y_D1] = np.radians(rng.uniform(10.0, 20.0))
        xc = np.full(n_x + pad, 0.01)
        u, sig, dxc = (
            np.full(3 + pad, np.nan),
            np.full(n_s + pad, np.nan),
            np.full(n_x + pad, np.nan),
        )
        start, following = np.full(max(n_x, 1) + pad, np.nan), np.full(max(n_x, 1) + pad, np.nan)
        compiled.c_output(0.1, y.ctypes.data, xc.ctypes.data, u.ctypes.data, sig.ctypes.data)
        compiled.c_derivative(0.1, y.ctypes.data, xc.ctypes.data, u.ctypes.data, dxc.ctypes.data)
        compiled.c_init(y.ctypes.data, start.ctypes.data)
        compiled.c_step(
            0.1,
            y.ctypes.data,
            0.002,
            xc.ctypes.data,
            u.ctypes.data,
            sig.ctypes.data,
            following.ctypes.data,
        )
        for values, used in (
            (u, 3),
            (sig, n_s),
            (dxc, n_x),
            (start, max(n_x, 1)),
            (following, max(n_x, 1)),
        ):
            assert np.all(np.isnan(values[used:])) and not np.any(np.isnan(values[:used]))


@needs_compiler
@pytest.mark.parametrize("name", list(EXPORTS))
def test_the_single_precision_build_compiles_warning_free_and_has_no_double(
    controllers, name, tmp_path
):
    files = single_precision_files(controllers[name])
    assert not any(re.search(r"\bdouble\b", text) for text in files.values())
    for file, text in files.items():
        (tmp_path / file).write_text(text)
    (tmp_path / f"{name}_f64.c").write_text(adapter_source(name, f"hmv_{name}"))
    compile_library(tmp_path, name, tmp_path / "single.so", [f"{name}_f64.c"])
    single, double = (
        CompiledController(controllers[name], single=True),
        CompiledController(controllers[name]),
    )
    y = np.zeros(offsets.NY)
    y[offsets.Y_OM : offsets.Y_OM + 3] = (0.02, 0.15, -0.01)
    y[offsets.Y_D1] = np.radians(15.0)
    xc = double.init(y)
    u_single, u_double = single.output(0.0, y, xc)[0], double.output(0.0, y, xc)[0]
    # a single-precision law: equal to the double one to float precision, and not the same bits
    assert np.allclose(u_single, u_double, rtol=1e-5, atol=1e-6 * np.abs(u_double).max())
    assert not np.array_equal(u_single, u_double)


@needs_compiler
def test_a_compiler_error_is_one_config_error_line(tmp_path):
    (tmp_path / "pd.c").write_text("int f(void) { return 0 }\n")
    with pytest.raises(ConfigError, match="compiler: rejected the exported pd.c"):
        compile_library(tmp_path, "pd", tmp_path / "pd.so")


@pytest.fixture(scope="module")
def interp_library(tmp_path_factory):
    if find_compiler() is None:
        pytest.skip("no C compiler on this machine (set CC)")
    folder = tmp_path_factory.mktemp("interp")
    (folder / "interp.c").write_text(
        "#include <math.h>\n"
        + helper_source(["interp"])
        + "double table_interp(double x, const double *xp, const double *fp, int n)\n"
        "{\n    return interp(x, xp, fp, n, 1);\n}\n"
    )
    subprocess.run(
        [
            find_compiler(),
            *STRICT_FLAGS,
            *BUILD_FLAGS,
            "-o",
            str(folder / "interp.so"),
            str(folder / "interp.c"),
            "-lm",
        ],
        check=True,
    )
    library = ctypes.CDLL(str(folder / "interp.so"))
    library.table_interp.argtypes = (
        ctypes.c_double,
        ctypes.c_void_p,
        ctypes.c_void_p,
        ctypes.c_int,
    )
    library.table_interp.restype = ctypes.c_double
    return library


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.floats(-10.0, 10.0), min_size=1, max_size=12, unique=True),
    st.floats(-20.0, 20.0),
    st.integers(0, 2**32 - 1),
)
def test_the_tables_interpolation_rule_is_numpys(interp_library, points, x, seed):
    # the known answer is NumPy's np.interp (numba's, which the Python schedule calls, is its
    # transcription); the table points themselves and the ends are hit too
    xp = np.sort(np.asarray(points))
    fp = np.random.default_rng(seed).normal(size=xp.size) * 100.0
    for value in (x, xp[0], xp[-1], xp[len(xp) // 2]):
        got = interp_library.table_interp(value, xp.ctypes.data, fp.ctypes.data, xp.size)
        assert got == np.interp(value, xp, fp)


# --- PT-ADP's implementation variants ----------------------------------------------------------
PTADP_VARIANTS = {
    "boundary_layer": {"switching": "boundary_layer"},
    "boundary_layer_sampled": {"switching": "boundary_layer_sampled"},
    "implicit": {"switching": "implicit"},
    "super_twisting": {"switching": "super_twisting"},
    "delay_compensation": {"delay_compensation_s": 0.004},
    "moment_lowpass": {"moment_lowpass_hz": 20.0},
    "all_three": {
        "switching": "super_twisting",
        "delay_compensation_s": 0.004,
        "moment_lowpass_hz": 20.0,
    },
}


@needs_compiler
@pytest.mark.parametrize("variant", ["super_twisting", "all_three", "implicit"])
def test_a_ptadp_variant_compiles_strictly_and_writes_only_its_states(
    controllers, variant, tmp_path
):
    controller = make_controller("ptadp", controllers["ptadp"].nominal, **PTADP_VARIANTS[variant])
    files = exported_files(controller)
    for file, text in files.items():
        (tmp_path / file).write_text(text)
    compile_library(tmp_path, "ptadp", tmp_path / "variant.so")
    assert f"#define HMV_PTADP_NXC {controller.n_states}" in files["ptadp_params.h"]
    _assert_writes_within_the_declared_sizes(controller)


@needs_compiler
@pytest.mark.parametrize("scenario", PAPER)
@pytest.mark.parametrize("variant", list(PTADP_VARIANTS))
def test_the_exported_step_replays_every_ptadp_variant(controllers, variant, scenario):
    sc = SCENARIOS[scenario]()
    controller = make_controller("ptadp", sc.vehicle, **PTADP_VARIANTS[variant])
    inputs = logged_inputs(sc, controller)
    report = replay(inputs, controller, CompiledController(controller))
    assert report.python_reproduced
    assert all(v == 0.0 for v in report.worst.values()), report  # bit for bit
    # not the printed law's path: the printed law, fed the same inputs, commands otherwise
    printed, pn = controllers["ptadp"], controller.nominal.pack()
    pc, sig = printed.pack(), np.empty(printed.n_signals)
    differs = [
        not np.array_equal(
            printed.output(inputs.t[j], inputs.y[j], inputs.xc[j, :33].copy(), pc, pn, sig),
            inputs.u[j],
        )
        for j in range(1, inputs.t.size, 200)
    ]
    assert any(differs)


# --- the replay drift test ------------------------------------------------------------------------
class _LoggedRuns(dict):
    """(controller name, scenario) -> its logged inputs, each run on first use."""

    def __init__(self, controllers):
        super().__init__()
        self.controllers = controllers

    def __missing__(self, key):
        name, scenario = key
        self[key] = logged_inputs(SCENARIOS[scenario](), self.controllers[name])
        return self[key]


@pytest.fixture(scope="module")
def logged(controllers):
    return _LoggedRuns(controllers)


def test_the_relative_difference_has_its_known_answers():
    assert relative_difference([1.0, 0.0, -2.0], [1.0, 0.0, -2.0]).tolist() == [0.0, 0.0, 0.0]
    assert relative_difference([1.0 + 2**-52], [1.0])[0] == pytest.approx(2**-52 / (1 + 2**-52))
    assert relative_difference([1e-3], [0.0], magnitude=10.0)[0] == pytest.approx(1e-4)
    assert relative_difference([np.inf], [1.0])[0] == np.inf


@needs_compiler
@pytest.mark.parametrize("scenario", PAPER)
@pytest.mark.parametrize("name", list(EXPORTS))
def test_the_exported_step_replays_the_python_controller(controllers, logged, name, scenario):
    inputs = logged[(name, scenario)]
    report = replay(inputs, controllers[name], CompiledController(controllers[name]))
    assert report.python_reproduced  # the inputs are exactly the ones the controller saw
    assert report.samples == inputs.t.size > 5000
    if scenario == "paper_realistic":
        assert "next_xc" in report.worst and inputs.next_xc.shape[0] == report.samples - 1
    # the Python and the C sum every product in index order, without fused multiply-adds: bit
    # for bit, but the point systems' initial states (the Python solves A_j x = B_j v(0), the C
    # multiplies by A_j^-1 B_j solved at export: a last-bit difference on the terms' scale)
    steps = {k: v for k, v in report.worst.items() if k != "init"}
    assert all(v == 0.0 for v in steps.values()), report
    assert report.worst.get("init", 0.0) <= (1e-12 if name in ("lti_systems", "lpv_of") else 0.0)


def _drifted_file(request, tmp_path, name: str, source: str) -> Path:
    """``source`` as the file ``name``.py, for a drifted copy of a law to be imported from.

    The file is kept between runs in pytest's cache folder (its bytes and modification time
    unchanged while the source is), so that numba finds the copy's compiled code there instead
    of compiling it again on every run (most of a drift test's time); the test's own folder when
    pytest's cache is off. The drifted law is the same either way.
    """
    cache = getattr(request.config, "cache", None)
    folder = tmp_path if cache is None else cache.mkdir("export_c_drifted_laws")
    path = folder / f"{name}.py"
    if not path.is_file() or path.read_text() != source:  # replaced whole: another run may read it
        partial = folder / f"{name}.py.{os.getpid()}.tmp"
        partial.write_text(source)
        os.replace(partial, path)
    return path


@needs_compiler
def test_a_changed_coefficient_of_the_python_law_fails_the_replay(
    controllers, logged, tmp_path, monkeypatch, request
):
    source = Path(pd_module.__file__).read_text()
    changed = source.replace("a0 = -kp * e1[0]", "a0 = -1.000001 * kp * e1[0]")
    assert changed != source
    path = _drifted_file(request, tmp_path, "pd_changed", changed)
    spec = importlib.util.spec_from_file_location("pd_changed", path)
    pd_changed = importlib.util.module_from_spec(spec)
    # importable by name while the test runs, and the drifted law packs the original module's
    # record type (the same fields): the next run reads this one's compiled code of the copy
    monkeypatch.setitem(sys.modules, "pd_changed", pd_changed)
    spec.loader.exec_module(pd_changed)
    monkeypatch.setattr(pd_changed, "PdParams", pd_module.PdParams)
    drifted = pd_changed.PD(controllers["pd"].nominal)
    exported = CompiledController(controllers["pd"])
    for scenario in PAPER:
        report = replay(logged[("pd", scenario)], drifted, exported)
        assert not report.python_reproduced
        assert report.worst["u"] > 1e-9 and report.first["u"] is not None


@needs_compiler
def test_a_changed_coefficient_of_a_python_lti_system_law_fails_the_replay(
    controllers, logged, tmp_path, monkeypatch, request
):
    # the systems' blended output of lti_systems, 1e-6 larger in Python: the replay, whose
    # tolerance is 1e-12 of the terms' scale, must see it
    source = Path(lti_module.__file__).read_text()
    changed = source.replace(
        "fb0 = fb0 + w * _system_output(", "fb0 = fb0 + 1.000001 * w * _system_output("
    )
    assert changed != source
    path = _drifted_file(request, tmp_path, "lti_changed", changed)
    spec = importlib.util.spec_from_file_location("lti_changed", path)
    lti_changed = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "lti_changed", lti_changed)  # pydantic resolves names there
    spec.loader.exec_module(lti_changed)
    # the drifted law packs the original module's record type: a type of this temporary module
    # in a shared compiled function's cache index would be unreadable by every later process
    monkeypatch.setattr(lti_changed, "SystemsTable", lti_module.SystemsTable)
    original = controllers["lti_systems"]
    drifted = lti_changed.LtiSystems(original.nominal, **original.params.model_dump())
    assert np.array_equal(drifted.pack(), original.pack())
    exported = CompiledController(original)
    for scenario in PAPER:
        report = replay(logged[("lti_systems", scenario)], drifted, exported)
        assert not report.python_reproduced
        assert report.worst["u"] > 1e-9 and report.first["u"] is not None
