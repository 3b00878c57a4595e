"""The declared boundary of the scheduled laws: the named tuple a schedule crosses into compiled
code as (:class:`lpv.controllers.schedule.ScheduleTable`, the adapters'
:class:`lpv.controllers.lti_adapter.SystemsTable`), and its flat layout in the C export.

Each field is checked against the description it is built from (the design's gains, layout and
trim table), and the compiled law is checked to read the fields it names: a record whose region
gains are swapped flies the other region's gain (the known answer ``u_trim + K_j v``, computed
here in NumPy), and a record whose trim fields are wrong moves the trim moment.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lpv.controllers.lti_adapter import SystemsTable
from lpv.controllers.schedule import ScheduleTable, schedule_table, scheduled_gain, scheduled_trim
from nonlinear import layout as L
from nonlinear.compiled_params import flat_values, record_packing
from nonlinear.plant import R_matrix
from nonlinear.vehicle import DEG
from safeio.errors import ConfigError
from tests.lpv.lti_examples import lqg_systems, lqr_gains
from workbench.export_c.export import params_header


def _measurement(sigma_deg: float, seed: int = 5) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.zeros(L.NY)
    y[L.Y_OM : L.Y_OM + 3] = np.array([0.02, 0.18, -0.05]) + rng.normal(size=3) * 0.01
    y[L.Y_W : L.Y_W + 3] = rng.normal(size=3) * 0.05
    y[L.Y_D1] = sigma_deg * DEG
    y[L.Y_OMC : L.Y_OMC + 3] = [0.05, 0.15, -0.07]
    y[L.Y_DOMC : L.Y_DOMC + 3] = rng.normal(size=3) * 0.01
    return y, rng.normal(size=3) * 0.01


def _design_state(y, xc) -> np.ndarray:
    e1 = y[L.Y_OM : L.Y_OM + 3] - y[L.Y_OMC : L.Y_OMC + 3]
    e2 = R_matrix(y[L.Y_OM : L.Y_OM + 3]) @ y[L.Y_W : L.Y_W + 3] - y[L.Y_DOMC : L.Y_DOMC + 3]
    return np.concatenate([e1, e2, xc])


@pytest.mark.parametrize("name", ["lpv_ref9", "lqr"])
def test_the_scheduled_controllers_pack_their_design_field_by_field(controllers, name):
    c = controllers[name]
    table, design, layout = c.pack(), c.design, c.design.layout
    assert type(table) is ScheduleTable and table._fields == (
        "overlap_rad",
        "boundaries_rad",
        "gains",
        "trim_sweep_rad",
        "trim_u_Nm",
    )
    assert table.overlap_rad == layout.overlap_deg * DEG
    assert np.array_equal(table.boundaries_rad, np.asarray(layout.boundaries_deg) * DEG)
    assert np.array_equal(table.gains, np.stack(design.gains))  # region j's gain at index j
    assert np.array_equal(table.trim_sweep_rad, design.trim_sigma_deg * DEG)
    assert np.array_equal(table.trim_u_Nm, design.trim_u)


def test_swapped_region_gains_fly_the_other_regions_gain(controllers):
    c = controllers["lqr"]
    table, layout = c.pack(), c.design.layout
    middle = 0.5 * (layout.sweep_range_deg[0] + layout.boundaries_deg[0])  # inside region 0
    y, xc = _measurement(middle)
    v = _design_state(y, xc)
    u_trim = scheduled_trim(middle * DEG, table)
    gains = table.gains.copy()
    gains[[0, 1]] = gains[[1, 0]]
    swapped = table._replace(gains=gains)
    pn = c.nominal.pack()
    u = c.output(0.0, y, xc, table, pn, np.zeros(c.n_signals))
    u_swapped = c.output(0.0, y, xc, swapped, pn, np.zeros(c.n_signals))
    K0, K1 = c.design.gains[0], c.design.gains[1]
    np.testing.assert_allclose(u, u_trim + K0 @ v, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(u_swapped, u_trim + K1 @ v, rtol=1e-12, atol=1e-9)
    assert np.max(np.abs(u_swapped - u)) > 1e-3 * np.max(np.abs(u - u_trim))


def test_the_trim_fields_are_read_by_name(controllers):
    c = controllers["lqr"]
    table = c.pack()
    sweep = 0.5 * (table.trim_sweep_rad[0] + table.trim_sweep_rad[1])
    doubled = table._replace(trim_u_Nm=2.0 * table.trim_u_Nm)
    shifted = table._replace(trim_sweep_rad=table.trim_sweep_rad + 0.5 * DEG)
    u = scheduled_trim(sweep, table)
    expected = [np.interp(sweep, table.trim_sweep_rad, table.trim_u_Nm[:, i]) for i in range(3)]
    np.testing.assert_array_equal(u, expected)
    np.testing.assert_array_equal(scheduled_trim(sweep, doubled), 2.0 * u)
    assert not np.array_equal(scheduled_trim(sweep, shifted), u)


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 4),
    overlap=st.floats(0.0, 0.4),
    seed=st.integers(0, 2**16),
    where=st.floats(0.0, 1.0),
)
def test_the_gain_is_the_documented_blend_of_the_records_regions(n, overlap, seed, where):
    # the known answer: regions 1 rad wide from 0; inside a band of half-width overlap around
    # boundary b the blend w K_k + (1 - w) K_(k+1), w = (b + overlap - sigma) / (2 overlap)
    rng = np.random.default_rng(seed)
    gains = rng.normal(size=(n, 3, 9))
    boundaries = np.arange(1.0, n)
    table = schedule_table(boundaries, overlap, list(gains), [0.0], [[0.0, 0.0, 0.0]])
    sigma = where * n
    k = int(np.argmin(np.abs(boundaries - sigma))) if n > 1 else 0
    if n > 1 and abs(sigma - boundaries[k]) < overlap:
        w = (boundaries[k] + overlap - sigma) / (2.0 * overlap)
        expected = w * gains[k] + (1.0 - w) * gains[k + 1]
    else:
        expected = gains[min(int(np.searchsorted(boundaries, sigma, side="right")), n - 1)]
    np.testing.assert_allclose(scheduled_gain(sigma, table), expected, rtol=1e-14, atol=1e-14)


def test_the_flat_layout_is_field_by_field_and_the_export_reads_it_there(controllers):
    c = controllers["lqr"]
    table = c.pack()
    layout = record_packing(table)
    flat = np.asarray(table)
    np.testing.assert_array_equal(flat, flat_values(table))
    for field in table._fields:
        start, size = layout.offsets[field.upper()], layout.sizes[field.upper()]
        np.testing.assert_array_equal(flat[start : start + size], np.ravel(getattr(table, field)))
    header = params_header(c, "hmv_lqr")
    assert f"#define HMV_LQR_C_GAINS {layout.offsets['GAINS']} " in header
    assert f"#define HMV_LQR_N_REGIONS {len(table.gains)}\n" in header
    assert f"#define HMV_LQR_N_TRIM {len(table.trim_sweep_rad)}\n" in header
    assert "gains[1][2][8] [N m per design-state unit]" in header
    assert "trim_u_Nm[0][2] [N m]" in header


def test_the_adapters_pack_the_schedule_then_their_systems(controllers):
    lqr = controllers["lqr"]
    adapter = lqg_systems(lqr)
    gains, systems = lqr_gains(lqr).pack(), adapter.pack()
    assert type(gains) is SystemsTable and type(systems) is SystemsTable
    assert gains._fields[: len(ScheduleTable._fields)] == ScheduleTable._fields
    assert np.array_equal(gains.orders, np.zeros(len(lqr.design.gains), dtype=np.int64))
    assert gains.matrices.size == 0
    orders = [s.order for s in adapter._systems]
    assert systems.orders.tolist() == orders
    assert systems.matrices.size == sum(n * n + 9 * n + 3 * n for n in orders)


@pytest.mark.parametrize(
    ("field", "parts"),
    [
        ("gains", {"gains": [np.zeros((3, 8))]}),
        ("gains", {"gains": []}),
        ("boundaries", {"boundaries": [0.1, 0.2]}),
        ("boundaries", {"boundaries": [0.3, 0.2], "gains": [np.zeros((3, 9))] * 3}),
        ("overlap", {"overlap": -0.01}),
        ("overlap", {"boundaries": [0.1, 0.2], "overlap": 0.06, "gains": [np.zeros((3, 9))] * 3}),
        ("trim table", {"trim_u": np.zeros((3, 3))}),
        ("trim table", {"trim_sigma": [0.2, 0.1]}),
    ],
)
def test_a_malformed_schedule_is_refused_naming_the_part(field, parts):
    given = {
        "boundaries": [0.2],
        "overlap": 0.0,
        "gains": [np.zeros((3, 9))] * 2,
        "trim_sigma": [0.1, 0.3],
        "trim_u": np.zeros((2, 3)),
    }
    given.update(parts)
    with pytest.raises(ConfigError) as err:
        schedule_table(**given)
    assert err.value.field == field
