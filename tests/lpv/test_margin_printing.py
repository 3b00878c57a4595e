"""Margins printed in python-control's terms beside the workbench's: the upward and downward gain
margins with the one python-control's ``stability_margins`` reports, and the delay margin spelled
out (never "DM", which also reads as disk margin).

Known answer: python-control's own ``stability_margins`` on each channel loop of
:func:`lpv.analysis.loops.loops` (its ``gm``, the crossing nearest 0 dB).
"""

from __future__ import annotations

import math
import re
import warnings

import control
import pytest

from lpv.analysis.loops import loops
from lpv.analysis.margins import python_control_gain_margin_db
from workbench.cli import main

SWEEPS_DEG = (7.5, 15.0, 22.5)


def test_the_reported_gain_margin_is_python_controls(controllers):
    """At 15 deg the pitch loop's python-control margin is the reduction one (about -23.5 dB),
    the roll loop's the upward one: both branches are checked against stability_margins."""
    picked = set()
    for sweep in SWEEPS_DEG:
        lp = loops(controllers["lqr"], sweep)
        for m, loop in zip(lp.margins, lp.channel_loops):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                gm = control.stability_margins(loop)[0]
            assert m.python_control_gain_margin_db == pytest.approx(20 * math.log10(gm), abs=1e-6)
            picked.add("down" if m.python_control_gain_margin_db == m.gain_reduction_margin_db else "up")
    assert picked == {"up", "down"}


@pytest.mark.parametrize("up, down, reported", [
    (21.2, -28.6, 21.2), (26.9, -23.5, -23.5), (None, -23.5, -23.5), (12.0, None, 12.0), (None, None, None),
])
def test_the_margin_nearer_0_db_is_the_one_reported(up, down, reported):
    assert python_control_gain_margin_db(up, down) == reported


def _margin_lines(out: str) -> list[str]:
    return [line for line in out.splitlines() if "GM up" in line]


@pytest.mark.parametrize("argv", [("lpv", "loop", "--controller", "lqr", "--sweep-deg", "15"),
                                  ("lpv", "margins", "--controller", "lqr", "--sweep-grid", "1")])
def test_the_command_line_prints_both_gain_margins_and_spells_out_the_delay_margin(capsys, controllers,
                                                                                   argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    assert status == 0, err
    lines = _margin_lines(out)
    assert len(lines) == 3 and not re.search(r"\bDM\b", out), out
    pitch = loops(controllers["lqr"], 15.0).margins[1]
    assert pitch.python_control_gain_margin_db == pitch.gain_reduction_margin_db
    shown = re.search(r"python-control's stability_margins: (\S+) dB", lines[1]).group(1)
    assert float(shown) == pytest.approx(pitch.gain_reduction_margin_db, abs=0.06)
    assert all("delay margin" in line and ", down " in line for line in lines)
    assert "disk margin" in out
