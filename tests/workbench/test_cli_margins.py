"""``python -m workbench study margins``: JSON output and one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from workbench.cli import main

ROOT = Path(__file__).resolve().parents[2]


def cli(*args):
    return subprocess.run([sys.executable, "-m", "workbench", "study", "margins", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


def test_margins_of_a_nonlinear_controller_as_json():
    proc = cli("--controller", "pd", "--sweep-deg", 15, "--delay-tolerance-s", 0.01, "--gain-tolerance-db", 1.0,
               "--workers", 1, "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["controller"] == "pd" and out["spec"]["sweep_deg"] == 15.0 and "converged" in out["criterion"]
    for channel in ("roll", "pitch", "yaw"):
        margins = out["channels"][channel]
        assert set(margins) == {"delay_margin_s", "gain_margin_db", "gain_reduction_margin_db"}
        assert margins["delay_margin_s"] > 0.0 and margins["gain_margin_db"] > 0.0
    assert "linear" not in out   # no linear reference for a nonlinear controller


def test_bad_margin_options_exit_2_with_one_line(capsys):
    """Run by :func:`workbench.cli.main` in this process, which ``python -m workbench`` runs as
    ``sys.exit(main())`` (the subprocess above shows that path for this command)."""
    for args in (("--controller", "pd", "--delay-tolerance-s", -0.001),
                 ("--controller", "nosuch"),
                 ("--controller", "lqr", "--sweep-deg", 55.0),        # outside the LQR design's range
                 ("--controller", "pd", "--sweep-deg", 75.0)):        # outside the model's range
        status = main(["study", "margins", *map(str, args)])
        out, err = capsys.readouterr()
        assert status == 2 and out == "", args
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err
