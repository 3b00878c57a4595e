"""The fine verification grid is bounded before any work (lpv.analysis.verify.verify_points).

``lpv design --verify-step 1e-9`` designed first, then tried to allocate 149 GiB for 2e10 sweeps,
in both methods. The spacing is now checked against :data:`lpv.analysis.verify.MAX_VERIFY_POINTS` before
the design: exit 2 and one line naming ``--verify-step`` and the least spacing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lpv.analysis.verify import MAX_VERIFY_POINTS, verify_points, verify_schedule
from nonlinear.vehicle import VehicleModel
from safeio.errors import ConfigError
from workbench.cli import main


def test_point_counts_of_known_grids():
    assert verify_points(0.25, (5.0, 25.0)) == 81
    assert verify_points(100.0, (5.0, 25.0)) == 2                      # wider than the range: both ends
    assert verify_points(20.0 / (MAX_VERIFY_POINTS - 1), (5.0, 25.0)) == MAX_VERIFY_POINTS


@pytest.mark.parametrize("step", [1e-9, 0.0, -0.25, math.nan, math.inf, 20.0 / MAX_VERIFY_POINTS])
def test_the_api_refuses_an_unbounded_grid_before_allocating(step):
    with pytest.raises(ConfigError) as err:
        verify_schedule(VehicleModel(), np.zeros(1), (5.0, 25.0), step_deg=step)
    assert err.value.field == "verify.step_deg" and f"at most {MAX_VERIFY_POINTS}" in err.value.message


@pytest.mark.parametrize("method", ["regional", "pdlf"])
@pytest.mark.parametrize("step", ["1e-9", "0", "-1", "nan", "inf"])
def test_the_command_line_refuses_it_before_the_design(capsys, monkeypatch, method, step):
    import lpv.synthesis.pdlf_design
    import lpv.synthesis.regional

    def no_design(*args, **kwargs):
        raise AssertionError("designed before checking --verify-step")

    monkeypatch.setattr(lpv.synthesis.regional, "design_regional", no_design)
    monkeypatch.setattr(lpv.synthesis.pdlf_design, "design_pdlf", no_design)
    status = main(["lpv", "design", "--method", method, f"--verify-step={step}"])
    err = capsys.readouterr().err.strip()
    assert status == 2 and len(err.splitlines()) == 1
    assert err.startswith("error: --verify-step: must be a finite spacing >= 0.002 deg")
    assert f"at most {MAX_VERIFY_POINTS} verification points" in err
