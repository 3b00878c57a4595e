"""The design JSON is self-contained: lpv.recheck recomputes every certificate from the file alone.

lpv.recheck imports only NumPy and SciPy. Its H-infinity norm is first trusted
on systems with a known norm (a first-order lag, 1; a second-order resonance,
``1 / (2 zeta sqrt(1 - zeta^2))``); then, on a two-region design written by
``lpv design --json --out``, its decay rates, H-infinity norms, effort and scaled
gain norms must agree with the design's own figures to 1e-6 relative, and a file
whose gain was altered must fail. ``lpv design --config`` reads the same design
from TOML with the options' validation.
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np
import pytest

import lpv.recheck
from lpv.recheck import hinf_norm, recheck
from workbench.cli import main

SMALL = ["--regions", "2", "--sweep-range", "10", "20", "--points", "2"]


def test_recheck_imports_only_numpy_and_scipy():
    tree = ast.parse(Path(lpv.recheck.__file__).read_text())
    roots = {(n.module if isinstance(n, ast.ImportFrom) else a.name).split(".")[0]
             for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
             for a in (n.names if isinstance(n, ast.Import) else [n])}
    assert roots <= {"__future__", "json", "sys", "numpy", "scipy"}


@pytest.mark.parametrize("zeta", [0.05, 0.2, 0.5])
def test_hinf_norm_of_known_systems(zeta):
    assert hinf_norm([[-1.0]], [[1.0]], [[1.0]]) == pytest.approx(1.0, rel=1e-9)
    A = [[0.0, 1.0], [-1.0, -2.0 * zeta]]
    assert hinf_norm(A, [[0.0], [1.0]], [[1.0, 0.0]]) == pytest.approx(1 / (2 * zeta * np.sqrt(1 - zeta**2)),
                                                                       rel=1e-8)
    assert hinf_norm([[1.0]], [[1.0]], [[1.0]]) == np.inf


@pytest.fixture(scope="module")
def design_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("design") / "design.json"
    assert main(["lpv", "design", *SMALL, "--json", "--out", str(path)]) == 0
    return path


def test_every_certificate_is_recomputed_from_the_file_alone(design_file, capsys):
    capsys.readouterr()
    report = json.loads(design_file.read_text())
    for region in report["regions"]:
        for point in region["grid_points"]:
            assert {"A", "B", "Bw", "C", "D", "K", "state_scale", "input_scale", "solver", "status",
                    "solve_time_s", "compile_time_s"} <= set(point)
    results = recheck(design_file)
    assert len(results) == 2
    for r in results:
        assert r["certified"] and r["residual"] <= 1e-6
        assert r["max_relative_difference"] <= 1e-6
    assert lpv.recheck.main([str(design_file)]) == 0


def test_an_altered_gain_fails_the_recheck(design_file, tmp_path):
    report = json.loads(design_file.read_text())
    for point in report["regions"][0]["grid_points"]:
        point["K"] = (0.3 * np.array(point["K"])).tolist()     # a third of the gain: slower, larger H-inf
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(report))
    first = recheck(report)[0]
    assert first["max_relative_difference"] > 1e-3
    assert lpv.recheck.main([str(bad)]) == 1


def test_design_from_a_config_file_with_options_overriding(tmp_path, capsys):
    config = tmp_path / "design.toml"
    config.write_text('[lpv]\nn_regions = 1\nsweep_range_deg = [10.0, 15.0]\npoints_per_region = 2\n'
                      '[lmi]\ngamma = 3.0\ndecay = 0.4\n[weights]\nW_e = 2500.0\n')
    assert main(["lpv", "design", "--config", str(config), "--decay", "0.6", "--json"]) == 0
    spec = json.loads(capsys.readouterr().out)["spec"]
    assert spec["n_regions"] == 1 and spec["sweep_range_deg"] == [10.0, 15.0]
    assert spec["lmi"]["gamma"] == 3.0 and spec["lmi"]["decay"] == 0.6 and spec["weights"]["W_e"] == [2500.0] * 3


@pytest.mark.parametrize("text, field", [
    ("[lmi]\ndecay = -1.0\n", "lmi.decay"),                 # the bound of --decay
    ("[lmi]\ngama = 3.0\n", "lmi.gama"),                    # unknown key
    ("[lpv]\nn_regions = 0\n", "lpv.n_regions"),            # the bound of --regions
    ("[lpv]\nstrict = 1\n", "lpv.strict"),
    ("[design]\nn_regions = 2\n", "--config table"),    # a table the file may not hold
])
def test_a_bad_config_is_refused_like_a_bad_option(tmp_path, capsys, text, field):
    config = tmp_path / "bad.toml"
    config.write_text(text)
    assert main(["lpv", "design", "--config", str(config)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith(f"error: {field}") and err.count("\n") == 1
