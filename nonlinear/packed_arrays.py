"""The controllers' packed arrays, declared once; their offsets are generated into one module.

Each controller's compiled functions read flat float64 arrays: parameters ``pc``, controller
states ``xc`` and logged signals ``sig``. Each array is declared here as a
:class:`~nonlinear.packing.Packing`, and this declaration is the source of truth:
``python -m nonlinear.packed_arrays --write`` emits every offset as an explicit ``int`` constant
into :mod:`nonlinear._offsets` (``<OWNER>_<prefix><key>``, for example ``PTADP_C_PA``), which
the controllers import by name. ``--check`` exits 1 when that module is stale, and the test
suite checks the same.

The scheduled linear controllers of :mod:`lpv.controllers` declare their arrays here too, beside
the others, so that a single generated module holds every offset; a declaration is names and
units only.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from nonlinear import layout as L
from nonlinear.adp import N_PAPER_BASIS
from nonlinear.packing import Packing, entries, entry, numbered, render_offsets

#: The generated module of offsets.
OFFSETS_PATH = Path(__file__).with_name("_offsets.py")
#: The command that writes :data:`OFFSETS_PATH`.
COMMAND = "python -m nonlinear.packed_arrays --write"

# --- pd: computed-torque PD (nonlinear.controllers.pd) -------------------------------------------
#: PD's packed parameters pc
PD_PARAMS = Packing("C_", "NC", (entry("KP", "k_p"), entry("KD", "k_d"),
                                 entry("FL", "feedback_linearisation")))
#: PD's logged signals sig
PD_SIGNALS = Packing("S_", "NSIG", (entries("E1", "e1", L.STATE_NAMES[:3], "rad"),))

# --- esoft: ESO-based fault-tolerant controller (nonlinear.controllers.esoft) ----------------------
_AXES = L.STATE_NAMES[0:3]    # gamma, phi, psi
_RATES = L.STATE_NAMES[3:6]   # p, q, r

#: ESOFT's packed parameters pc
ESOFT_PARAMS = Packing("C_", "NC", (
    entry("RZ"), entry("KZ1"), entry("KZ2"), entry("TAU"), entry("K1"), entry("K2"), entry("K3"),
    entry("K4"), entry("ETA"), entry("ROM"),
    entries("BA1", "beta_att1", _AXES), entries("BA2", "beta_att2", _AXES), entry("DA"),
    entry("TA"),
    entries("BR1", "beta_rate1", _RATES), entries("BR2", "beta_rate2", _RATES), entry("DR"),
    entry("TR"),
))
#: ESOFT's controller states xc
ESOFT_STATES = Packing("X_", "NXC", (
    entries("A1", "td_att.Omega_c", _AXES, "rad", "."),
    entries("A2", "td_att.dOmega_c", _AXES, "rad/s", "."),
    entries("ZO1", "eso_att.Omega", _AXES, "rad", "."),
    entries("ZO2", "eso_att.f", _AXES, "rad/s", "."),
    entries("B1", "td_rate.omega_c", _RATES, "rad/s", "."),
    entries("B2", "td_rate.domega_c", _RATES, "rad/s^2", "."),
    entries("ZW1", "eso_rate.omega", _RATES, "rad/s", "."),
    entries("ZW2", "eso_rate.f", _RATES, "rad/s^2", "."),
))
#: ESOFT's logged signals sig
ESOFT_SIGNALS = Packing("S_", "NSIG", (
    entries("OMC", "omega_c", _RATES, "rad/s", "."), entries("EW", "e_omega", _RATES, "rad/s", "."),
    entries("DHAT", "d_hat", "xyz", "N m", "."),
))

# --- ptadp: prescribed-time ADP (nonlinear.controllers.ptadp) -------------------------------------
_CHANNELS = L.STATE_NAMES[:3]   # gamma, phi, psi

#: PT-ADP's packed parameters pc: the gains, then c, Q (row-major), the diagonals of R, A1 and A2
PTADP_PARAMS = Packing("C_", "NC", (
    entry("K"), entry("Q_ALPHA"), entry("M"), entry("EPS"), entry("XI"), entry("L"), entry("PA"),
    entry("PC"), entry("TAU"), entry("WA"), entry("WC"), entry("ADP"), entry("WIDTH"), entry("SS"),
    entry("SM"),
    entries("C", "c", _CHANNELS), numbered("QW", "Q", 9), numbered("R", "R", 3),
    numbered("A1", "A1_", N_PAPER_BASIS), numbered("A2", "A2_", N_PAPER_BASIS),
))
#: PT-ADP's controller states xc
PTADP_STATES = Packing("X_", "NXC", (
    entries("LAM", "lambda", _CHANNELS, "rad/s^2"), numbered("WA", "W_a", N_PAPER_BASIS, "1"),
    numbered("WC", "W_c", N_PAPER_BASIS, "1"),
))
#: PT-ADP's logged signals sig
PTADP_SIGNALS = Packing("S_", "NSIG", (
    entries("S", "S", _CHANNELS, "rad/s"), entries("CHI", "chi", _CHANNELS, "rad/s^2"),
    entries("V", "v", _CHANNELS, "1/s"), entries("MRL", "M_RL", "xyz", "N m"),
    entries("URL", "U_RL", "xyz", "N m"), entries("US", "U_s", "xyz", "N m"),
    entry("UPS", "Upsilon", "1"), entry("HJB", "delta_HJB", "1"),
    entry("NWA", "W_a_norm", "1"), entry("NWC", "W_c_norm", "1"),
))

# --- lpv: lpv_ref9 and lqr, the scheduled linear controllers (lpv.controllers) -------------------
#: the scheduled linear controllers' states xc: the integrals of e1
LPV_STATES = Packing("X_", "NXC", (entries("XI", "xi", L.STATE_NAMES[:3], "rad s"),))
#: the scheduled linear controllers' logged signals sig
LPV_SIGNALS = Packing("S_", "NSIG", (entry("SIGMA", "sigma_meas", "rad"),
                                     entries("UFF", "u_trim", "xyz", "N m"),
                                     entries("UFB", "u_fb", "xyz", "N m")))

#: Every declared array as (owner, title, packing), in the order of the generated module.
DECLARED = (
    ("PD", "pd: parameters pc", PD_PARAMS),
    ("PD", "pd: signals sig", PD_SIGNALS),
    ("ESOFT", "esoft: parameters pc", ESOFT_PARAMS),
    ("ESOFT", "esoft: controller states xc", ESOFT_STATES),
    ("ESOFT", "esoft: signals sig", ESOFT_SIGNALS),
    ("PTADP", "ptadp: parameters pc", PTADP_PARAMS),
    ("PTADP", "ptadp: controller states xc", PTADP_STATES),
    ("PTADP", "ptadp: signals sig", PTADP_SIGNALS),
    ("LPV", "lpv_ref9, lqr: controller states xc", LPV_STATES),
    ("LPV", "lpv_ref9, lqr: signals sig", LPV_SIGNALS),
)


def offsets_source() -> str:
    """The source text of :mod:`nonlinear._offsets` generated from :data:`DECLARED`.

    Returns
    -------
    str
        Python source: a header naming :data:`COMMAND`, then one ``int`` constant per line.
    """
    return render_offsets(DECLARED, COMMAND, "nonlinear.packed_arrays")


def main(argv=None) -> int:
    """Write (``--write``) or check (``--check``) the generated module :data:`OFFSETS_PATH`.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 written or up to date, 1 stale (``--check``), 2 a file that this command
        did not generate is in the way (it is left untouched).
    """
    parser = argparse.ArgumentParser(prog="python -m nonlinear.packed_arrays",
                                     description="Generate nonlinear/_offsets.py from the declarations.")
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true", help="write the generated module")
    mode.add_argument("--check", action="store_true", help="exit 1 when the module is stale")
    args = parser.parse_args(argv)
    source = offsets_source()
    current = OFFSETS_PATH.read_text() if OFFSETS_PATH.exists() else None
    if args.check:
        if current != source:
            print(f"{OFFSETS_PATH.name} is stale: run {COMMAND}", file=sys.stderr)
            return 1
        return 0
    docstring = current.split('"""', 2)[1] if current and current.startswith('"""') else ""
    if current is not None and COMMAND not in docstring:
        print(f"{OFFSETS_PATH}: not generated by {COMMAND}; left untouched", file=sys.stderr)
        return 2
    if current != source:
        OFFSETS_PATH.write_text(source)
    return 0


if __name__ == "__main__":
    sys.exit(main())
