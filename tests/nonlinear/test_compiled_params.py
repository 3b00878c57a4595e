"""Controller parameters cross into compiled code as a record named like ``Params``.

The record's fields are the ``Params`` fields (then the derived values), each carrying the
validated value, and its flat layout for the C export is checked on a hand-counted record.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest
from pydantic import BaseModel

from hmv.registry import make_controller
from nonlinear.compiled_params import (
    compiled_form,
    flat_values,
    is_record,
    params_record,
    record_from,
    record_packing,
)
from nonlinear.controllers.esoft import ESOFT, EsoftParams
from nonlinear.controllers.pd import PD, PdParams
from nonlinear.controllers.ptadp import PTADP, PtadpParams
from nonlinear.vehicle import VehicleModel

NOMINAL = VehicleModel()


class _Example(BaseModel):
    gain: float = 1.0
    on: bool = True
    pair: tuple[float, float] = (2.0, 3.0)
    square: tuple[tuple[float, float], tuple[float, float]] = ((4.0, 5.0), (6.0, 7.0))
    law: Literal["a", "b"] = "a"


_ExampleRecord = params_record(
    "_ExampleRecord", _Example, __name__, {"code": "the law's code [1]"}, ("law",)
)


def test_pd_crosses_with_the_names_of_its_params():
    assert PdParams._fields == tuple(PD.Params.model_fields)
    assert PD.Params.model_fields["k_p"].description in PdParams.__doc__
    controller = PD(NOMINAL, k_p=9.0, k_d=3, feedback_linearisation=False)
    packed = controller.pack()
    assert is_record(packed) and compiled_form(packed) is packed
    assert packed == (9.0, 3.0, False)
    assert type(packed.k_d) is float and type(packed.feedback_linearisation) is bool
    for name in PdParams._fields:
        assert getattr(packed, name) == getattr(controller, name)


def test_esoft_crosses_with_the_names_of_its_params():
    assert EsoftParams._fields == tuple(ESOFT.Params.model_fields)
    packed = ESOFT(NOMINAL, beta_att1=(1.0, 2.0, 3.0), kappa_3=7.0).pack()
    assert packed.beta_att1 == (1.0, 2.0, 3.0) and packed.kappa_3 == 7.0


def test_ptadp_crosses_what_its_law_reads_by_the_names_of_its_params():
    """Every field is a Params field or a declared derived value; the choices given by name and
    the initial states stay behind. Hand-counted flat layout: A1 after eps, xi, Q (9), R (9),
    l and c (3); the 11 derived values after the 62 entries of the 16 parameters."""
    derived = set(PtadpParams._fields) - set(PTADP.Params.model_fields)
    assert {"k", "m", "switching_law", "lowpass_rate"} <= set(PtadpParams._fields)
    assert derived == {"q_alpha", "m", "width", "s_S", "s_M", "switching_law", "layer"} | {
        "st_alpha",
        "st_beta",
        "lowpass_rate",
    }
    assert not {"switching", "exponent", "W_a0", "lambda0"} & set(PtadpParams._fields)
    controller = PTADP(NOMINAL, T_c=2.0, p_a=0.3, switching="super_twisting", st_gain=4.0)
    packed = controller.pack()
    assert packed.p_a == 0.3 and packed.k == controller.k and packed.switching_law == 3.0
    assert packed.st_alpha == 1.5 * 2.0 and packed.st_beta == 1.1 * 4.0
    layout = record_packing(packed)
    assert layout.offsets["A1"] == 2 + 9 + 9 + 1 + 3
    assert layout.offsets["K"] == 62 and layout.size == 62 + 11
    assert np.array_equal(flat_values(packed)[layout.offsets["R"] :][:9], np.eye(3).ravel())


def test_the_compiled_pd_reads_its_gains_by_name():
    """u is linear in (k_p, k_d) without feedback linearisation: u(kp, kd) = u(kp, 0) + u(0, kd),
    and u(0, 0) = 0; a swapped field would break the sum's parts, not the sum."""
    rng = np.random.default_rng(3)
    y, pn = rng.normal(0.0, 0.2, 22), NOMINAL.pack()
    y[6] = 0.3

    def u(kp, kd):
        params = PD(NOMINAL, k_p=kp, k_d=kd, feedback_linearisation=False).pack()
        return PD.output(0.0, y, np.zeros(0), params, pn, np.empty(3))

    assert np.array_equal(u(0.0, 0.0), np.zeros(3))
    np.testing.assert_allclose(u(4.0, 2.0), u(4.0, 0.0) + u(0.0, 2.0), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(u(8.0, 0.0), 2.0 * u(4.0, 0.0), rtol=1e-12)
    assert not np.allclose(u(4.0, 0.0), u(0.0, 4.0))


def test_a_record_is_laid_out_flat_field_by_field():
    """Hand-counted: gain at 0, on at 1, pair at 2-3, square row by row at 4-7, code at 8."""
    record = record_from(_ExampleRecord, _Example(), code=2)
    assert record._fields == ("gain", "on", "pair", "square", "code")
    assert record.code == 2.0 and record.on is True
    layout = record_packing(record)
    assert layout.constants() == {
        "C_GAIN": 0,
        "C_ON": 1,
        "C_PAIR": 2,
        "C_SQUARE": 4,
        "C_CODE": 8,
        "NC": 9,
    }
    assert layout.names[4:8] == ("square[0][0]", "square[0][1]", "square[1][0]", "square[1][1]")
    assert np.array_equal(flat_values(record), [1.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 2.0])


@pytest.mark.parametrize(
    "build, error",
    [
        (lambda: record_from(_ExampleRecord, _Example()), ValueError),  # code not given
        (lambda: record_from(_ExampleRecord, _Example(), code=1.0, other=2.0), ValueError),
        (lambda: record_from(_ExampleRecord, _Example(), code="fast"), TypeError),
        (lambda: params_record("R", _Example, __name__, exclude=("nothing",)), ValueError),
    ],
)
def test_a_record_that_cannot_cross_is_refused(build, error):
    with pytest.raises(error):
        build()


@pytest.mark.parametrize("name", ["pd", "esoft", "ptadp"])
def test_every_params_field_that_crosses_carries_its_value(name):
    controller = make_controller(name, NOMINAL)
    packed = controller.pack()
    fields = type(controller.params).model_fields
    crossing = [f for f in packed._fields if f in fields and f not in type(packed).derived]
    assert crossing
    for field in crossing:
        value = getattr(controller.params, field)
        assert np.array_equal(np.asarray(getattr(packed, field), dtype=float), value), field
