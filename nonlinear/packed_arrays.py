"""The packed arrays of compiled code, declared once; their offsets are generated into one module.

The simulator, the plant and the controllers' compiled functions read flat float64 arrays: the
plant state ``x``, the measurement ``y``, the guidance command, the vehicle model ``p``, the
plant's logged outputs (:mod:`nonlinear.layout` imports their offsets), the flight computer's
and the guards' settings, the guard log and the streamed metrics' accumulators, and each
controller's parameters ``pc``, states ``xc`` and logged signals ``sig``. Each array is declared
here as a :class:`~nonlinear.packing.Packing`, and this declaration is the source of truth:
``python -m nonlinear.packed_arrays --write`` emits every offset as an explicit ``int`` constant
into :mod:`nonlinear._offsets` (``<OWNER>_<prefix><key>``, for example ``PTADP_S_UPS``; the
layout's without an owner, ``Y_OMC``), which :mod:`nonlinear.layout` and the controllers import
by name. ``--check`` exits 1 when that module is stale, and the test
suite checks the same.

The scheduled linear controllers of :mod:`lpv.controllers.scheduled` declare their arrays here too,
beside the others, so that a single generated module holds every offset; a declaration is names and
units only.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from nonlinear.adp import N_PAPER_BASIS
from nonlinear.packing import Packing, entries, entry, numbered, render_offsets

#: The generated module of offsets.
OFFSETS_PATH = Path(__file__).with_name("_offsets.py")
#: The command that writes :data:`OFFSETS_PATH`.
COMMAND = "python -m nonlinear.packed_arrays --write"

# --- the plant, the guidance and the vehicle model (nonlinear.layout) -----------------------------
_ANGLES = ("gamma", "phi", "psi")
_SURFACES = ("a", "e", "r")  # aileron, elevator, rudder

#: plant state x (SI units, angles in rad)
STATE = Packing(
    "",
    "NX",
    (
        entries("OM", "", _ANGLES, "rad", ""),  # Omega: roll, pitch, yaw angles
        entries("W", "", ("p", "q", "r"), "rad/s", ""),  # omega: body rates
        entry("D1", "delta1", "rad"),  # sweep angle
        entry("D1D", "delta1_dot", "rad/s"),  # sweep rate
        entries("D2", "delta2", _SURFACES, "rad"),  # surface deflections
        entries("D2D", "delta2", [f"{s}_dot" for s in _SURFACES], "rad/s"),  # surface rates
    ),
)
#: measurement y: the plant's measured states, then the guidance commands
MEASUREMENT = Packing(
    "Y_",
    "NY",
    (
        entries("OM", "", _ANGLES, "rad", ""),
        entries("W", "", ("p", "q", "r"), "rad/s", ""),
        entry("D1", "delta1", "rad"),
        entry("D1D", "delta1_dot", "rad/s"),
        entries("D2", "delta2", _SURFACES, "rad"),
        entries("OMC", "Omega_c", _ANGLES, "rad"),
        entries("DOMC", "dOmega_c", _ANGLES, "rad/s"),
        entries("DDOMC", "ddOmega_c", _ANGLES, "rad/s^2"),
        entry("D1C", "delta1c", "rad"),
        entry("D1CD", "delta1c_dot", "rad/s"),
    ),
)
#: guidance command parameters: per attitude channel i,
#: Omega_c_i(t) = C0[i] + AMP[i] sin(FREQ[i] t + PHASE[i]); the sweep command delta_1c goes
#: smoothly from SW_START to SW_END over [SW_T0, SW_T0 + SW_DUR]
REFERENCE = Packing(
    "R_",
    "NR",
    (
        entries("C0", "c0", _ANGLES, "rad"),
        entries("AMP", "amp", _ANGLES, "rad"),
        entries("FREQ", "freq", _ANGLES, "rad/s"),
        entries("PHASE", "phase", _ANGLES, "rad"),
        entry("SW_START", "sweep_start", "rad"),
        entry("SW_END", "sweep_end", "rad"),
        entry("SW_T0", "sweep_t0", "s"),
        entry("SW_DUR", "sweep_duration", "s"),
    ),
)


def _model_block(key: str, size: int = 1):
    return entry(key) if size == 1 else numbered(key, key.lower(), size)


#: vehicle model parameters p (one model: the plant's true one or a controller's nominal one),
#: packed by :meth:`nonlinear.vehicle.VehicleModel.pack`
MODEL = Packing(
    "P_",
    "NP",
    (
        # mass properties
        _model_block("JF", 9),  # fuselage inertia about O, row-major 3x3 [kg m^2]
        _model_block("M0"),  # fuselage mass [kg]
        _model_block("M1"),  # one wing's mass [kg]
        _model_block("XP"),  # wing pivot x [m]
        _model_block("YP"),  # wing pivot |y| [m]
        _model_block("LW"),  # pivot-to-wing-centre-of-mass distance [m]
        _model_block(
            "IROD"
        ),  # one wing's own inertia about its centre of mass, along-span [kg m^2]
        _model_block("S0X"),  # fuselage centre-of-mass x relative to O [m]
        _model_block("S0Z"),  # fuselage centre-of-mass z relative to O [m]
        _model_block("GRAV"),  # gravitational acceleration [m/s^2]
        _model_block("SWEEP_REF"),  # delta_1 at which the sweep-dependence variable s is 0 [rad]
        _model_block("SWEEP_UNIT"),  # sweep change for s = 1 [rad]
        # flight condition (constant-velocity flight)
        _model_block("VEL"),  # airspeed V [m/s]
        _model_block("QBAR"),  # dynamic pressure [Pa]
        _model_block("SREF"),  # reference area [m^2]
        _model_block("CREF"),  # reference chord [m]
        _model_block("BREF"),  # reference span [m]
        _model_block("HEAD", 3),  # velocity direction, inertial frame (unit vector)
        # aerodynamic coefficients as polynomials in alpha [deg] at the flight Mach,
        # 6 coefficients each (alpha^0 .. alpha^5), already scaled by mismatch factors
        *(_model_block(c, 6) for c in ("CLB", "CLP", "CLR", "CM0", "CMQ", "CNB", "CNP", "CNR")),
        _model_block("KM_SLOPE"),  # k_m = 1 + KM_SLOPE * s
        _model_block("DCM0_SLOPE"),  # Delta C_m0 = DCM0_SLOPE * s
        # control surfaces (virtual): moment per axis = G0[i] (1 + GEFF_SLOPE s) delta_2[i]
        _model_block("G0", 3),  # surface moment gain at s = 0 [N m/rad]
        _model_block("GEFF_SLOPE"),
        _model_block("D2MAX"),  # surface deflection limit [rad]
        _model_block("D2RATE"),  # surface rate limit [rad/s] (inf: off)
        _model_block("W2"),
        _model_block("Z2"),  # surface actuator natural frequency [rad/s], damping
        _model_block("W1"),
        _model_block("Z1"),  # sweep mechanism natural frequency [rad/s], damping
        # disturbances: d_ext_i = DAMP sin(DFREQ t + DPHASE) [N m, rad/s, rad]
        _model_block("DAMP", 3),
        _model_block("DFREQ", 3),
        _model_block("DPHASE", 3),
        _model_block("KUS"),  # unsteady morphing moment gain [N m s/rad]
        _model_block("DUS", 3),  # its direction per axis
        # switches (1.0 on, 0.0 off)
        _model_block("ON_AERO"),
        _model_block("ON_GRAV"),
        _model_block("ON_DIST"),
        _model_block("ON_ACT"),
        _model_block("ALPHA_MIN"),
        _model_block("ALPHA_MAX"),  # validity range of the aerodynamic fits [rad]
        _model_block("PHI_MAX"),  # gimbal-lock guard: |phi| above this stops the run [rad]
    ),
)
#: plant auxiliary outputs, logged each step (sat_*: deflection command at the limit or rate
#: limiter active; rate_sat_*: rate limiter active)
AUX = Packing(
    "A_",
    "NAUX",
    (
        entry("ALPHA", "alpha", "rad"),
        entry("BETA", "beta", "rad"),
        entries("MB", "Mb", "xyz", "N m"),
        entries("MG", "Mg", "xyz", "N m"),
        entries("MSG", "Msg", "xyz", "N m"),
        entries("D", "d", "xyz", "N m"),
        entries("M", "M", "xyz", "N m"),
        entries("D2C", "delta2c", _SURFACES, "rad"),
        entries("SAT", "sat", _SURFACES, "1"),
        entry("VALID", "alpha_valid", "1"),
        entries("RSAT", "rate_sat", _SURFACES, "1"),
    ),
)

# --- the flight computer, the guards and the streamed metrics ----------------------------------
#: flight-computer parameters (:meth:`nonlinear.scenario.FlightComputer.pack`; delays in steps)
FLIGHT_COMPUTER = Packing(
    "FC_",
    "NFC",
    (
        entry("SAMPLE_STEPS", "sample_steps", "1"),
        entry("DISCRETE", "discrete", "1"),
        entry("DELAY_STEPS", "delay_steps", "1"),
        entry("SENSED", "sensed", "1"),
        entry("ATT_QUANTUM", "attitude_quantum", "rad"),
        entry("RATE_QUANTUM", "rate_quantum", "rad/s"),
        entry("PERTURBED", "perturbed", "1"),
        entries("GAIN", "command_gain", "xyz", "1"),
        entries("CMD_DELAY_STEPS", "command_delay_steps", "xyz", "1"),
        entries("CMD_REFERENCE", "command_reference", "xyz", "N m"),
    ),
)
#: guard settings (:meth:`nonlinear.guards.Guards.pack`): actions 0 off, 1 warn, 2 stop
GUARDS = Packing(
    "G_",
    "NG",
    (
        entry("ALPHA", "alpha_action", "1"),
        entry("RATES", "rates_action", "1"),
        entry("RATES_MAX", "rates_max", "rad/s"),
        entry("ATTITUDE", "attitude_action", "1"),
        entry("ATTITUDE_MAX", "attitude_max", "rad"),
    ),
)
#: columns of a guard-log row (one row per guard)
GUARD_LOG = Packing(
    "GL_",
    "NGL",
    (
        entry("FIRST_STEP", "first_step", "1"),
        entry("FIRST_VALUE", "first_value"),
        entry("WORST_VALUE", "worst_value"),
        entry("WORST_EXCESS", "worst_excess"),
        entry("STEPS", "steps", "1"),
    ),
)
#: per-channel columns of the streamed metrics' accumulator (one row per channel): each
#: compensated sum takes two columns (the sum, then the low-order part it lost); after the
#: ``C_SETTLE`` fixed columns come 3 per settling threshold
STREAM_CHANNEL = Packing(
    "C_",
    "C_SETTLE",
    (
        entry("PEAK", "peak"),
        entries("EFFORT", "effort", ("sum", "lost")),
        entries("ENERGY", "energy", ("sum", "lost")),
        entries("CHATTER", "chatter", ("sum", "lost")),
        entries("SAT", "saturated", ("sum", "lost")),
        entry("PREV_ABS", "previous_abs"),
        entry("PREV_SQ", "previous_square"),
        entry("PREV_U", "previous_u"),
        entry("PREV_ON", "previous_on"),
    ),
)
#: whole-run entries of the streamed metrics' accumulator
STREAM_TOTAL = Packing(
    "T_",
    "N_TOTAL",
    (
        entries("SAT", "saturated", ("sum", "lost")),
        entry("PREV_ON", "previous_on"),
        entry("PREV_T", "previous_t"),
        entry("COUNT", "count"),
        entry("SLOT", "ring_slot"),
    ),
)

# --- pd: computed-torque PD (nonlinear.controllers.pd) -------------------------------------------
#: PD's logged signals sig
PD_SIGNALS = Packing("S_", "NSIG", (entries("E1", "e1", STATE.names[:3], "rad"),))

# --- esoft: ESO-based fault-tolerant controller (nonlinear.controllers.esoft) ---------------------
_AXES = STATE.names[0:3]  # gamma, phi, psi
_RATES = STATE.names[3:6]  # p, q, r

#: ESOFT's controller states xc
ESOFT_STATES = Packing(
    "X_",
    "NXC",
    (
        entries("A1", "td_att.Omega_c", _AXES, "rad", "."),
        entries("A2", "td_att.dOmega_c", _AXES, "rad/s", "."),
        entries("ZO1", "eso_att.Omega", _AXES, "rad", "."),
        entries("ZO2", "eso_att.f", _AXES, "rad/s", "."),
        entries("B1", "td_rate.omega_c", _RATES, "rad/s", "."),
        entries("B2", "td_rate.domega_c", _RATES, "rad/s^2", "."),
        entries("ZW1", "eso_rate.omega", _RATES, "rad/s", "."),
        entries("ZW2", "eso_rate.f", _RATES, "rad/s^2", "."),
    ),
)
#: ESOFT's logged signals sig
ESOFT_SIGNALS = Packing(
    "S_",
    "NSIG",
    (
        entries("OMC", "omega_c", _RATES, "rad/s", "."),
        entries("EW", "e_omega", _RATES, "rad/s", "."),
        entries("DHAT", "d_hat", "xyz", "N m", "."),
    ),
)

# --- ptadp: prescribed-time ADP (nonlinear.controllers.ptadp) -------------------------------------
_CHANNELS = STATE.names[:3]  # gamma, phi, psi

#: PT-ADP's controller states xc: lambda and the weights; the super-twisting integrals z and the
#: low-passed moment M_f only in a variant that uses them (:data:`PTADP_BASE_STATES` otherwise)
PTADP_STATES = Packing(
    "X_",
    "NXC",
    (
        entries("LAM", "lambda", _CHANNELS, "rad/s^2"),
        numbered("WA", "W_a", N_PAPER_BASIS, "1"),
        numbered("WC", "W_c", N_PAPER_BASIS, "1"),
        entries("Z", "st_z", _CHANNELS, "rad/s^2"),
        entries("MF", "M_f", "xyz", "N m"),
    ),
)
#: the number of PT-ADP's states in the printed law (lambda, W_a, W_c)
PTADP_BASE_STATES = 3 + 2 * N_PAPER_BASIS
#: PT-ADP's logged signals sig
PTADP_SIGNALS = Packing(
    "S_",
    "NSIG",
    (
        entries("S", "S", _CHANNELS, "rad/s"),
        entries("CHI", "chi", _CHANNELS, "rad/s^2"),
        entries("V", "v", _CHANNELS, "1/s"),
        entries("MRL", "M_RL", "xyz", "N m"),
        entries("URL", "U_RL", "xyz", "N m"),
        entries("US", "U_s", "xyz", "N m"),
        entry("UPS", "Upsilon", "1"),
        entry("HJB", "delta_HJB", "1"),
        entry("NWA", "W_a_norm", "1"),
        entry("NWC", "W_c_norm", "1"),
    ),
)

# --- lpv: lpv_ref9 and lqr, the scheduled linear controllers (lpv.controllers.scheduled) ----------
#: the scheduled linear controllers' states xc: the integrals of e1
LPV_STATES = Packing("X_", "NXC", (entries("XI", "xi", STATE.names[:3], "rad s"),))
#: the scheduled linear controllers' logged signals sig
LPV_SIGNALS = Packing(
    "S_",
    "NSIG",
    (
        entry("SIGMA", "sigma_meas", "rad"),
        entries("UFF", "u_trim", "xyz", "N m"),
        entries("UFB", "u_fb", "xyz", "N m"),
    ),
)

#: Every declared array as (owner, title, packing), in the order of the generated module.
DECLARED = (
    ("", "plant state x", STATE),
    ("", "measurement y", MEASUREMENT),
    ("", "guidance command parameters", REFERENCE),
    ("", "vehicle model parameters p", MODEL),
    ("", "plant auxiliary outputs", AUX),
    ("", "flight-computer parameters", FLIGHT_COMPUTER),
    ("", "guard settings", GUARDS),
    ("", "guard-log columns", GUARD_LOG),
    ("", "streamed metrics: per-channel accumulator columns", STREAM_CHANNEL),
    ("", "streamed metrics: whole-run accumulator entries", STREAM_TOTAL),
    ("PD", "pd: signals sig", PD_SIGNALS),
    ("ESOFT", "esoft: controller states xc", ESOFT_STATES),
    ("ESOFT", "esoft: signals sig", ESOFT_SIGNALS),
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
    parser = argparse.ArgumentParser(
        prog="python -m nonlinear.packed_arrays",
        description="Generate nonlinear/_offsets.py from the declarations.",
    )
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
