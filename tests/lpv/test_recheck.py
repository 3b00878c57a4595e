"""The design JSON is self-contained: lpv.analysis.recheck recomputes every certificate from the file alone.

lpv.analysis.recheck imports only NumPy and SciPy. Its H-infinity norm is first trusted
on systems with a known norm (a first-order lag, 1; a second-order resonance,
``1 / (2 zeta sqrt(1 - zeta^2))``); then, on a two-region design written by
``lpv design --json --out``, its decay rates, H-infinity norms, effort and scaled
gain norms must agree with the design's own figures to 1e-6 relative. Every tampering
of the gain or the certificate fails with status 1 (K x 10, K x 1.05 consistently or in
``synthesis.K`` alone, a third of K with the figures rewritten to match), as does a file
that certifies nothing; every input that is not a regional design file is one line with
status 2. ``lpv design --config`` reads the same design from TOML with the options'
validation.
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np
import pytest

import lpv.analysis.recheck
from lpv.analysis.recheck import hinf_norm, recheck
from workbench.cli import main

SMALL = ["--regions", "2", "--sweep-range", "10", "20", "--points", "2"]


def test_recheck_imports_only_numpy_and_scipy():
    tree = ast.parse(Path(lpv.analysis.recheck.__file__).read_text())
    roots = {(n.module if isinstance(n, ast.ImportFrom) else a.name).split(".")[0]
             for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
             for a in (n.names if isinstance(n, ast.Import) else [n])}
    assert roots <= {"__future__", "argparse", "json", "os", "stat", "sys", "numpy", "scipy"}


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
        assert r["certified"] and r["checked"] and r["residual"] <= 1e-6 and not r["problems"]
        assert r["max_relative_difference"] <= 1e-6
    assert lpv.analysis.recheck.main([str(design_file)]) == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert err == "" and len(lines) == 4
    assert "trusts the file's design plants A, B, Bw, C, D" in lines[0] and "the gain K" in lines[0]
    assert [line.split(": ")[:2] for line in lines[1:3]] == [["region 1", "re-checked"],
                                                             ["region 2", "re-checked"]]
    assert lines[3] == "re-checked: all 2 regions"


def _scaled_gain(report, factor, *, everywhere=True):
    """The gain of region 1 scaled: in synthesis.K and (everywhere) the K of each grid point."""
    region = report["regions"][0]
    region["synthesis"]["K"] = (factor * np.array(region["synthesis"]["K"])).tolist()
    if everywhere:
        for point in region["grid_points"]:
            point["K"] = region["synthesis"]["K"]
    return report


def _uncertified(report, keep_regions=True):
    for region in report["regions"]:
        region["synthesis"]["certified"] = False
    if not keep_regions:
        report["regions"] = []
    return report


def _third_gain_with_matching_figures(report):
    """A third of the gain at every grid point, with the file's decay and H-inf figures rewritten
    to those of the new gain (slower, larger H-inf): only the certificate check can see it."""
    report = _scaled_gain(report, 0.3)
    region = report["regions"][0]
    K = np.array(region["synthesis"]["K"])
    for point in region["grid_points"]:
        A, B, Bw, C, D = (np.array(point[k]) for k in ("A", "B", "Bw", "C", "D"))
        point["decay"] = float(-np.max(np.linalg.eigvals(A + B @ K).real))
        point["hinf"] = hinf_norm(A + B @ K, Bw, C + D @ K)
    return report


def _replace(path, value):
    def edit(report):
        target = report
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
        return report
    return edit


def _delete(path):
    def edit(report):
        target = report
        for key in path[:-1]:
            target = target[key]
        del target[path[-1]]
        return report
    return edit


# a failed check: exit 1, the region's line says FAILS and why
FAILED_CHECKS = {
    "K x 10": (lambda r: _scaled_gain(r, 10.0), "region 1: FAILS: LMI residual"),
    "K x 1.05": (lambda r: _scaled_gain(r, 1.05), "region 1: FAILS: LMI residual"),
    "K x 1.05 in synthesis.K only": (lambda r: _scaled_gain(r, 1.05, everywhere=False),
                                     "the K of a grid point is not the region's gain synthesis.K"),
    "a third of K, figures rewritten": (_third_gain_with_matching_figures, "region 1: FAILS:"),
    "K x 1e300": (lambda r: _scaled_gain(r, 1e300), "region 1: FAILS:"),
    "X replaced": (_replace(["regions", 1, "synthesis", "X"], (2 * np.eye(9)).tolist()),
                   "region 2: FAILS:"),
    "decay figure edited": (_replace(["regions", 0, "grid_points", 0, "decay"], 9.0),
                            "the file's figures differ"),
    "a figure beyond floats": (_replace(["regions", 0, "grid_points", 0, "decay"], 10**400),
                               "the file's figures differ"),
    "nothing certified": (_uncertified, "FAILS: nothing certified"),
    "one region not certified": (_replace(["regions", 1, "synthesis", "certified"], False),
                                 "region 2: FAILS: not certified in the file"),
}


@pytest.mark.parametrize("case", list(FAILED_CHECKS))
def test_a_failed_check_exits_1_and_says_which(design_file, tmp_path, capsys, case):
    edit, words = FAILED_CHECKS[case]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(edit(json.loads(design_file.read_text()))))
    capsys.readouterr()
    assert lpv.analysis.recheck.main([str(bad)]) == 1, case
    out, err = capsys.readouterr()
    assert err == "" and words in out, (case, out)
    assert out.splitlines()[-1].startswith("FAILS:"), case


def _pdlf_report():
    from lpv.synthesis.pdlf_design import PdlfSpec
    return {"spec": PdlfSpec().as_dict(), "certified": True, "synthesis": {}, "grid_points": []}


# input that is not a regional design file: exit 2, one line naming the field or the file
BAD_FILES = {
    "missing file": (None, "does not exist"),
    "empty file": (b"", "is empty"),
    "binary file": (bytes(range(256)) * 4, "is not UTF-8 text"),
    "not JSON": (b"{regions: 1", "is not JSON"),
    "a JSON list": (b"[1, 2]", "holds a JSON list"),
    "no regions": (lambda r: _uncertified(r, keep_regions=False), "file.regions: holds no region"),
    "NaN in A": (_replace(["regions", 0, "grid_points", 1, "A", 2, 3], float("nan")),
                 "regions[0].grid_points[1].A: holds a value that is not a finite number"),
    "inf in K": (_replace(["regions", 0, "synthesis", "K", 0, 0], float("inf")),
                 "regions[0].synthesis.K: holds a value that is not a finite number"),
    "an integer beyond floats in K": (_replace(["regions", 0, "synthesis", "K", 0, 0], 10**400),
                                      "regions[0].synthesis.K: must be a 2-D array of numbers"),
    "an integer beyond floats as decay": (_replace(["spec", "lmi", "decay"], 10**400),
                                          "spec.lmi.decay: must be a finite number"),
    "NaN decay spec": (_replace(["spec", "lmi", "decay"], float("nan")),
                       "spec.lmi.decay: must be a finite"),
    "missing X": (_delete(["regions", 1, "synthesis", "X"]), "regions[1].synthesis.X: missing"),
    "missing spec": (_delete(["spec"]), "file.spec: missing"),
    "missing regions": (_delete(["regions"]), "file.regions: missing"),
    "K of the wrong shape": (_replace(["regions", 0, "synthesis", "K"], [[1.0, 2.0]]),
                             "regions[0].synthesis.K: must have shape (3, 9)"),
    "a region that is a number": (_replace(["regions", 0], 7), "regions[0]: must be an object"),
    "certified as text": (_replace(["regions", 0, "synthesis", "certified"], "yes"),
                          "regions[0].synthesis.certified: must be a bool"),
    "the pdlf JSON": (lambda r: _pdlf_report(), "a rate-bounded design (lpv design --method pdlf)"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_a_file_that_is_not_a_regional_design_is_one_line_exit_2(design_file, tmp_path, capsys,
                                                                 case):
    content, words = BAD_FILES[case]
    path = tmp_path / "design.json"
    if callable(content):
        path.write_text(json.dumps(content(json.loads(design_file.read_text()))))
    elif content is not None:
        path.write_bytes(content)
    capsys.readouterr()
    assert lpv.analysis.recheck.main([str(path)]) == 2, case
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("error: "), (case, err)
    assert words in err, (case, err)


@pytest.mark.parametrize("kind", ["folder", "fifo", "device"])
def test_a_folder_a_named_pipe_or_an_endless_device_is_refused_unread(tmp_path, kind):
    # in a subprocess with a deadline: a blocking open of the pipe, or an unbounded read of the
    # device, would hang or exhaust memory instead of answering
    import os
    import subprocess
    import sys
    path = {"folder": tmp_path, "fifo": tmp_path / "pipe", "device": Path("/dev/zero")}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    root = Path(lpv.analysis.recheck.__file__).resolve().parents[1]
    done = subprocess.run([sys.executable, "-m", "lpv.analysis.recheck", str(path)], capture_output=True,
                          text=True, timeout=120, cwd=root)
    words = {"folder": "is a folder", "fifo": "is a named pipe", "device": "is a device"}[kind]
    assert done.returncode == 2 and done.stdout == "" and done.stderr.count("\n") == 1
    assert words in done.stderr


def test_help_and_bad_arguments(capsys):
    assert lpv.analysis.recheck.main(["--help"]) == 0
    out, _ = capsys.readouterr()
    assert out.startswith("usage: python -m lpv.analysis.recheck") and "Exit 0" in out
    for argv in ([], ["a.json", "b.json"], ["--frobnicate", "a.json"]):
        assert lpv.analysis.recheck.main(argv) == 2
        out, err = capsys.readouterr()
        assert out == "" and err.count("\n") == 1 and err.startswith("error: "), argv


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


def test_a_strict_design_shares_one_certificate_and_an_edited_share_fails(tmp_path, capsys):
    path = tmp_path / "strict.json"
    assert main(["lpv", "design", *SMALL, "--strict", "--json", "--out", str(path)]) == 0
    capsys.readouterr()
    report = json.loads(path.read_text())
    assert report["regions"][1]["synthesis"]["shared_with"] == ["region 1", "region 2"]
    assert lpv.analysis.recheck.main([str(path)]) == 0
    # X of region 2 changed by 1e-9 relative: the LMIs and figures still hold, the share does not
    X = np.array(report["regions"][1]["synthesis"]["X"])
    report["regions"][1]["synthesis"]["X"] = (X * (1 + 1e-9)).tolist()
    path.write_text(json.dumps(report))
    capsys.readouterr()
    assert lpv.analysis.recheck.main([str(path)]) == 1
    out = capsys.readouterr().out
    assert out.count("its certificate X is not the one it is said to share") == 2
