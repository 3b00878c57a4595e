"""Gridded LPV systems (lpv.gridded) and the vehicle's closed loops on a grid (lpv.gridded_build)."""

from __future__ import annotations

import os

import control
import numpy as np
import pytest

from lpv.gridded import Basis, GriddedLPV, load_npz, polynomial_basis
from lpv.gridded_build import finer_grid, rate_jacobian, schedule_system
from lpv.linearize import trim
from nonlinear.plant import inertia, inertia_derivative
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError
from tests.hang_guard import no_hang
from tests.lpv.lpv_examples import lpvtools_worst_case


def test_polynomial_basis_derivatives_match_finite_differences():
    grid = np.linspace(5.0, 25.0, 9)
    basis = polynomial_basis(grid, "1,s,s2,s3")
    h = 1e-5
    up, down = basis.at(grid + h), basis.at(grid - h)
    assert basis.names == ("1", "s", "s2", "s3")
    assert np.allclose((up.values - down.values) / (2 * h), basis.derivatives, rtol=1e-7, atol=1e-9)
    with pytest.raises(ConfigError, match="terms"):
        polynomial_basis(grid, "1,x")
    with pytest.raises(ConfigError, match="at least one"):
        polynomial_basis(grid, " ")


def test_from_statespace_and_file_round_trip(tmp_path):
    demo = lpvtools_worst_case()
    systems = [control.ss(demo.A[k], demo.B[k], demo.C[k], demo.D[k]) for k in range(demo.grid.size)]
    again = GriddedLPV.from_statespace(systems, demo.grid, demo.basis, rate_bound=0.1)
    for name in "ABCD":
        assert np.array_equal(getattr(again, name), getattr(demo, name))
    with pytest.raises(ConfigError, match="continuous-time"):
        GriddedLPV.from_statespace([control.ss(demo.A[0], demo.B[0], demo.C[0], demo.D[0], 0.1)] * 6, demo.grid,
                                   demo.basis)
    demo = demo.replace(A_rate=0.01 * demo.A)
    demo.save_npz(tmp_path / "demo.npz")
    loaded = load_npz(tmp_path / "demo.npz")
    assert loaded.rate_bound == demo.rate_bound and loaded.basis.names == demo.basis.names
    assert np.array_equal(loaded.A_rate, demo.A_rate)
    assert np.array_equal(loaded.basis.derivatives, demo.basis.derivatives)
    # interpolation keeps the grid points and is linear in between
    mid = demo.interpolated([2.0, 2.5, 7.0])
    assert np.array_equal(mid.A[0], demo.A[0]) and np.allclose(mid.A[1], 0.5 * (demo.A[0] + demo.A[1]))


def test_inconsistent_shapes_are_rejected():
    demo = lpvtools_worst_case()
    with pytest.raises(ConfigError, match="B: must have shape"):
        demo.replace(B=demo.B[:, :2])
    with pytest.raises(ConfigError, match="strictly increasing"):
        demo.replace(grid=demo.grid[::-1])
    with pytest.raises(ConfigError, match="basis_derivative"):
        Basis(np.ones((6, 2)), np.ones((6, 3)))
    with pytest.raises(ConfigError, match="at least one function"):
        Basis(np.ones((6, 0)), np.ones((6, 0)))
    with pytest.raises(ConfigError, match="rate_bound"):
        demo.with_rate_bound(-1.0)
    with pytest.raises(ConfigError, match="finite"):
        demo.replace(A=demo.A * np.nan)


def test_rate_jacobian_is_the_inertia_term(vehicle):
    # d(omega')/d(omega) gains -J^-1 dJ/dsigma sigma_dot about omega* = 0 (the Jdot omega term):
    # known from the analytic inertia derivative
    tr = trim(vehicle, 15)
    A1, nonaffinity = rate_jacobian(vehicle, tr)
    J, dJ = inertia(15 * DEG, vehicle.pack()), inertia_derivative(15 * DEG, vehicle.pack())
    assert np.allclose(A1[3:, 3:], -np.linalg.solve(J, dJ), rtol=1e-6, atol=1e-12)
    assert np.max(np.abs(A1[:3])) == 0.0 and nonaffinity < 1e-6


def test_schedule_system_of_the_regional_design(vehicle, ref9_design):
    grid = np.array([10.0, 15.0, 20.0])
    system = schedule_system(vehicle, ref9_design.schedule_table(), grid, weights=ref9_design.spec.weights,
                             rate_bound_deg_s=5.0)
    assert system.dims == (3, 9, 3, 6) and system.parameter_unit == "deg"
    assert any("Jdot" in n for n in system.notes) and any("K_us" in n for n in system.notes)
    assert all(np.max(np.linalg.eigvals(A).real) < -0.5 for A in system.A)   # the design's decay 0.5
    full = schedule_system(vehicle, ref9_design.schedule_table(), grid, weights=ref9_design.spec.weights,
                           actuators=True, rate_terms=False)
    assert full.dims == (3, 15, 3, 6) and full.A_rate is None
    assert any("left out of A" in n for n in full.notes)
    assert np.array_equal(finer_grid(grid, 4), np.linspace(10, 20, 9))


# --- a system file is bounded by its declared shapes before anything is unpacked ---------------
def _system_arrays(N=3, n=2, q=1, p=1, k=1):
    """The arrays of a small valid system file (stable A, grid 0..N-1)."""
    A = np.tile(-np.eye(n), (N, 1, 1))
    return {"grid": np.arange(float(N)), "A": A, "B": np.ones((N, n, q)), "C": np.ones((N, p, n)),
            "D": np.zeros((N, p, q)), "basis": np.ones((N, k)), "basis_derivative": np.zeros((N, k))}


def _saved(folder, arrays, name="system.npz"):
    path = folder / name
    np.savez(path, **arrays)
    return path


def _npy_member(zf, name, shape, *, dtype="<f8", data=b"", stream_zeros=0):
    """Write member ``name.npy`` with the header of ``shape`` and ``data`` (or zeros, streamed)."""
    import io
    from numpy.lib import format as npy_format
    header = io.BytesIO()
    npy_format.write_array_header_1_0(header, {"descr": dtype, "fortran_order": False,
                                               "shape": tuple(shape)})
    with zf.open(name + ".npy", "w", force_zip64=True) as member:
        member.write(header.getvalue())
        member.write(data)
        block = bytes(2**20)
        for _ in range(stream_zeros // len(block)):
            member.write(block)


def _forged(folder, shape, *, data=b"", stream_zeros=0, dtype="<f8"):
    """A system file whose ``A`` member carries a header of ``shape`` over ``data``."""
    import zipfile
    path = folder / "forged.npz"
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key, value in _system_arrays().items():
            if key != "A":
                with zf.open(key + ".npy", "w") as member:
                    np.lib.format.write_array(member, value)
        _npy_member(zf, "A", shape, dtype=dtype, data=data, stream_zeros=stream_zeros)
    return path


def _truncated(folder):
    path = _saved(folder, _system_arrays())
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    return path


def _with(**changes):
    return lambda folder: _saved(folder, {**_system_arrays(), **changes})


SYSTEM_FILES = [
    # (id, make the file in a folder, the rule in the one line)
    ("300-states", lambda f: _saved(f, _system_arrays(N=2, n=300)),
     "declares 300 states; at most 30 are analysed"),
    ("20000-grid-points", lambda f: _saved(f, _system_arrays(N=20000, n=1)),
     "declares 20000 grid points; at most 200 are analysed"),
    ("many-inputs", lambda f: _saved(f, _system_arrays(q=31)), "declares 31 inputs; at most 30"),
    ("many-basis-functions", lambda f: _saved(f, _system_arrays(k=11)), "11 basis functions"),
    ("points-times-states-squared", lambda f: _saved(f, _system_arrays(N=51, n=20)),
     "51 grid points of 20 states: grid points x states^2 = 20400, at most 20000"),
    # 104 MB of zeros deflate to about 100 kB: refused on the zip's declared size, never unpacked
    ("zip-bomb", lambda f: _forged(f, (13, 1000, 1000), stream_zeros=104 * 2**20),
     "bytes once unpacked, more than the 67108864 bytes (at most) read"),
    ("header-claims-a-huge-array", lambda f: _forged(f, (10**6, 10**6, 10**6), data=b"\0" * 64),
     "declares shape (1000000, 1000000, 1000000)"),
    ("header-claims-more-than-its-data", lambda f: _forged(f, (3, 50, 50), data=b"\0" * 64),
     "more than the 192 bytes its file holds (a forged header)"),
    ("object-array", lambda f: _forged(f, (3, 2, 2), dtype="|O", data=b"\0" * 64),
     "has dtype |O; only numbers"),
    ("damaged-header", lambda f: _forged(f, (3, 2, 2), dtype="nonsense", data=b"\0" * 96),
     "has a damaged .npy header"),
    ("truncated", _truncated, "is not an .npz file"),
    ("not-a-zip", lambda f: (f / "t.npz", (f / "t.npz").write_text("grid = [1, 2]"))[0],
     "is not an .npz file"),
    ("nan", _with(A=np.full((3, 2, 2), np.nan)), "A: must be finite"),
    ("inf-in-the-basis", _with(basis=np.full((3, 1), np.inf)), "basis: must be finite"),
    ("text-for-a-number", _with(rate_bound=np.array("fast")), "array 'rate_bound': must hold numbers"),
    ("missing-array", lambda f: _saved(f, {k: v for k, v in _system_arrays().items() if k != "D"}),
     "missing ['D']"),
    ("fifo", lambda f: (os.mkfifo(f / "p.npz"), f / "p.npz")[1], "is a named pipe"),
    ("dev-zero", lambda f: "/dev/zero", "is a device"),
    ("folder", lambda f: f, "is a folder"),
]


@pytest.mark.parametrize("make, rule", [(m, r) for _, m, r in SYSTEM_FILES],
                         ids=[i for i, _, _ in SYSTEM_FILES])
def test_a_bad_system_file_is_one_line_before_its_arrays_are_unpacked(tmp_path, make, rule):
    path = make(tmp_path)
    with no_hang(), pytest.raises(ConfigError) as caught:
        load_npz(path)
    assert rule in str(caught.value) and "\n" not in str(caught.value)


@pytest.mark.parametrize("N, n", [(200, 10), (50, 20), (22, 30)])
def test_a_file_at_the_limits_loads_exactly(tmp_path, N, n):
    arrays = _system_arrays(N=N, n=n, q=30, p=30, k=10)
    system = load_npz(_saved(tmp_path, arrays))
    assert system.dims == (N, n, 30, 30)   # (grid points, states, inputs, outputs)
    assert np.array_equal(system.B, arrays["B"]) and system.basis.values.shape == (N, 10)


def test_the_cli_refuses_a_fifo_as_the_system_file_in_one_line(tmp_path, capsys):
    from workbench import cli
    os.mkfifo(tmp_path / "system.npz")
    with no_hang():
        status = cli.main(["lpv", "analyze", "--system", str(tmp_path / "system.npz"),
                           "--rate-bound", "0.1"])
    out, err = capsys.readouterr()
    assert status == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("error: --system: is a named pipe (FIFO)")
