"""A controller added from outside the package: one parameter declaration and one registry line.

The temporary controller is a rate damper, ``u = -gain omega`` [N m]. The simulator measures the
plant state exactly (no sensor model) and logs the command of each step next to the state it was
computed from, so the logged command must equal ``-gain`` times the logged body rates: a known
answer that shows the declaration, the packing and the registry all reached the compiled run.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import Field

from hmv import REGISTRY, build_scenario, controller_parameters, make_controller, register, simulate
from hmv.registry import parameter_table
from nonlinear import layout as L
from nonlinear._jit import jit
from nonlinear.controllers.base import Controller, Parameters
from nonlinear.packing import Packing, entries, entry
from safeio.errors import ConfigError
from workbench.cli import main

PARAMS = Packing("C_", "NC", (entry("GAIN", "gain"),))
SIGNALS = Packing("S_", "NSIG", (entries("U", "u", "xyz", "N m"),))
PARAMS.export(globals())
SIGNALS.export(globals())


@jit
def _output(t, y, xc, pc, pn, sig):
    u = np.empty(3)
    for i in range(3):
        u[i] = -pc[C_GAIN] * y[L.Y_W + i]  # noqa: F821 (exported by PARAMS)
        sig[S_U + i] = u[i]  # noqa: F821 (exported by SIGNALS)
    return u


@jit
def _derivative(t, y, xc, u, pc, pn):
    return np.zeros(0)


class RateDamper(Controller):
    """u = -gain omega: the body rates damped, nothing else."""

    name = "rate_damper"

    class Params(Parameters):
        gain: float = Field(50.0, ge=0.0, le=1e4, description="moment per unit body rate [N m s/rad]")

    signal_names, signal_units = SIGNALS.names, SIGNALS.units
    output = staticmethod(_output)
    derivative = staticmethod(_derivative)

    def pack(self) -> np.ndarray:
        return PARAMS.pack(GAIN=self.gain)


@pytest.fixture
def registered():
    register(RateDamper)
    yield RateDamper
    REGISTRY.pop(RateDamper.name)


@pytest.fixture(scope="module")
def short_paper():
    return build_scenario("paper", duration_s=0.05)


def test_parameters_are_validated_from_the_declaration(registered, short_paper):
    nominal = short_paper.vehicle
    assert controller_parameters("rate_damper") == ["gain"]
    row = parameter_table("rate_damper")["gain"]
    assert (row.default, row.lower, row.upper, row.unit) == (50.0, 0.0, 1e4, "N m s/rad")
    assert make_controller("rate_damper", nominal, gain=3).options() == {"gain": 3.0}
    for value, rule in ((-1.0, "must be in [0, 10000]"), (2e4, "must be in [0, 10000]"),
                        ("2", "must be a number"), (True, "must be a number"), (np.nan, "finite")):
        with pytest.raises(ConfigError) as info:
            make_controller("rate_damper", nominal, gain=value)
        assert info.value.field == "rate_damper.gain" and rule in str(info.value), str(info.value)
    with pytest.raises(ConfigError, match="did you mean 'gain'") as info:
        make_controller("rate_damper", nominal, gian=1.0)
    assert info.value.field == "rate_damper.gian"


def test_registration_rejects_a_taken_name_or_a_missing_declaration(registered):
    class Impostor(RateDamper):
        pass

    with pytest.raises(ConfigError, match="already registered"):
        register(Impostor)

    class Undeclared(Controller):
        name = "undeclared"
        Params = dict

    with pytest.raises(ConfigError) as info:
        register(Undeclared)
    assert info.value.field == "Undeclared.Params"
    assert "undeclared" not in REGISTRY


def test_it_simulates_its_documented_law(registered, short_paper):
    result = simulate(short_paper, make_controller("rate_damper", short_paper.vehicle, gain=80.0))
    assert result.t.size == short_paper.n_steps + 1
    rates = np.column_stack([result["p"], result["q"], result["r"]])
    command = np.column_stack([result["u_x"], result["u_y"], result["u_z"]])
    assert np.abs(rates).max() > 1e-4  # the disturbance moves the vehicle: the check is not 0 == 0
    np.testing.assert_array_equal(command, -80.0 * rates)
    np.testing.assert_array_equal(result["sig.u_y"], result["u_y"])
    assert result.units["sig.u_x"] == "N m" and result.meta["controller_options"] == {"gain": 80.0}


def test_it_appears_in_the_cli_and_reads_its_toml_table(registered, tmp_path, capsys):
    with pytest.raises(SystemExit) as done:
        main(["simulate", "--help"])
    assert done.value.code == 0
    assert "rate_damper" in capsys.readouterr().out
    config = tmp_path / "damper.toml"
    config.write_text("[scenario]\nduration_s = 0.02\n[controllers.rate_damper]\ngain = 5.0\n")
    assert main(["simulate", "--controller", "rate_damper", "--config", str(config), "--json"]) == 0
    assert '"gain": 5.0' in capsys.readouterr().out
    config.write_text("[controllers.rate_damper]\ngain = -5.0\n")
    assert main(["simulate", "--controller", "rate_damper", "--config", str(config)]) == 2
    assert capsys.readouterr().err.strip() == "error: rate_damper.gain: must be in [0, 10000] (got -5.0)"


def test_the_built_in_declarations_give_every_bound_and_unit_once():
    """Every built-in parameter has a one-line description; the bounds the study reads are the
    ones validation enforces (a value just outside a declared bound is rejected)."""
    nominal = build_scenario("paper").vehicle
    for name in ("pd", "esoft", "ptadp"):
        for row in parameter_table(name).values():
            assert row.description and "\n" not in row.description, (name, row.name)
            for bound, inclusive, step in ((row.lower, row.lower_inclusive, -1.0), (row.upper, row.upper_inclusive, 1.0)):
                if bound is None or not isinstance(row.default, float):
                    continue
                outside = bound + step * (0.0 if not inclusive else max(abs(bound), 1.0) * 1e-3)
                with pytest.raises(ConfigError) as info:
                    make_controller(name, nominal, **{row.name: outside})
                assert info.value.field == f"{name}.{row.name}" and row.bounds_text() in str(info.value)
