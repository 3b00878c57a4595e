"""Index layout of the flat arrays the compiled functions read (defined once).

Plant state ``x`` (``NX`` entries, SI units, angles in rad)::

    x[OM:OM+3]   Omega = [gamma, phi, psi]   roll, pitch, yaw angles [rad]
    x[W:W+3]     omega = [p, q, r]           body rates [rad/s]
    x[D1]        delta_1                     sweep angle [rad]
    x[D1D]       d delta_1 / dt              sweep rate [rad/s]
    x[D2:D2+3]   delta_2                     surface deflections [aileron, elevator, rudder] [rad]
    x[D2D:D2D+3] d delta_2 / dt              surface rates [rad/s]

Measurement ``y`` (``NY`` entries): what the flight computer sees, the plant's
measured states plus the guidance commands::

    y[Y_OM:+3]    Omega            y[Y_W:+3]      omega
    y[Y_D1]       delta_1          y[Y_D1D]       d delta_1/dt
    y[Y_D2:+3]    delta_2
    y[Y_OMC:+3]   Omega_c          y[Y_DOMC:+3]   dOmega_c/dt     y[Y_DDOMC:+3]  d2Omega_c/dt2
    y[Y_D1C]      delta_1c         y[Y_D1CD]      d delta_1c/dt

Model parameters ``p`` (``NP`` entries): one vehicle model, either the plant's
true one or a controller's nominal one, packed by
:meth:`nonlinear.vehicle.VehicleModel.pack`. The ``P_*`` names below index it.
"""

# --- plant state -------------------------------------------------------------
OM, W, D1, D1D, D2, D2D = 0, 3, 6, 7, 8, 11
NX = 14
#: the three attitude channels, in the order of every per-channel array (x, y, z body axes)
CHANNELS = ("roll", "pitch", "yaw")
STATE_NAMES = ("gamma", "phi", "psi", "p", "q", "r", "delta1", "delta1_dot",
               "delta2_a", "delta2_e", "delta2_r", "delta2_a_dot", "delta2_e_dot", "delta2_r_dot")
STATE_UNITS = ("rad",) * 3 + ("rad/s",) * 3 + ("rad", "rad/s") + ("rad",) * 3 + ("rad/s",) * 3

# --- measurement -------------------------------------------------------------
Y_OM, Y_W, Y_D1, Y_D1D, Y_D2 = 0, 3, 6, 7, 8
Y_OMC, Y_DOMC, Y_DDOMC, Y_D1C, Y_D1CD = 11, 14, 17, 20, 21
NY = 22

# --- reference (guidance command) parameters --------------------------------
# per attitude channel i: Omega_c_i(t) = R_C0[i] + R_AMP[i] * sin(R_FREQ[i] * t + R_PHASE[i])
R_C0, R_AMP, R_FREQ, R_PHASE = 0, 3, 6, 9
# sweep command: delta_1c goes smoothly from R_SW_START to R_SW_END over
# [R_SW_T0, R_SW_T0 + R_SW_DUR] by  d0 + (d1 - d0) (s - sin(2 pi s) / (2 pi)), s in [0, 1]
R_SW_START, R_SW_END, R_SW_T0, R_SW_DUR = 12, 13, 14, 15
NR = 16

# --- model parameters --------------------------------------------------------
_names = [
    # mass properties
    ("JF", 9),        # fuselage inertia about O, row-major 3x3 [kg m^2]
    ("M0", 1),        # fuselage mass [kg]
    ("M1", 1),        # one wing's mass [kg]
    ("XP", 1),        # wing pivot x [m]
    ("YP", 1),        # wing pivot |y| [m]
    ("LW", 1),        # pivot-to-wing-centre-of-mass distance [m]
    ("IROD", 1),      # one wing's own inertia about its centre of mass, along-span [kg m^2]
    ("S0X", 1),       # fuselage centre-of-mass x relative to O [m]
    ("S0Z", 1),       # fuselage centre-of-mass z relative to O [m]
    ("GRAV", 1),      # gravitational acceleration [m/s^2]
    ("SWEEP_REF", 1), # delta_1 at which the sweep-dependence variable s is 0 [rad]
    ("SWEEP_UNIT", 1),# sweep change for s = 1 [rad]
    # flight condition (constant-velocity flight)
    ("VEL", 1),       # airspeed V [m/s]
    ("QBAR", 1),      # dynamic pressure [Pa]
    ("SREF", 1),      # reference area [m^2]
    ("CREF", 1),      # reference chord [m]
    ("BREF", 1),      # reference span [m]
    ("HEAD", 3),      # velocity direction, inertial frame (unit vector)
    # aerodynamic coefficients as polynomials in alpha [deg] at the flight Mach,
    # 6 coefficients each (alpha^0 .. alpha^5), already scaled by mismatch factors
    ("CLB", 6), ("CLP", 6), ("CLR", 6), ("CM0", 6), ("CMQ", 6), ("CNB", 6), ("CNP", 6), ("CNR", 6),
    ("KM_SLOPE", 1),  # k_m = 1 + KM_SLOPE * s
    ("DCM0_SLOPE", 1),# Delta C_m0 = DCM0_SLOPE * s
    # control surfaces (virtual): moment per axis = G0[i] (1 + GEFF_SLOPE s) delta_2[i]
    ("G0", 3),        # surface moment gain at s = 0 [N m/rad]
    ("GEFF_SLOPE", 1),
    ("D2MAX", 1),     # surface deflection limit [rad]
    ("D2RATE", 1),    # surface rate limit [rad/s] (inf: off)
    ("W2", 1), ("Z2", 1),  # surface actuator natural frequency [rad/s] and damping
    ("W1", 1), ("Z1", 1),  # sweep mechanism natural frequency [rad/s] and damping
    # disturbances
    ("DAMP", 3), ("DFREQ", 3), ("DPHASE", 3),  # d_ext_i = DAMP sin(DFREQ t + DPHASE) [N m, rad/s, rad]
    ("KUS", 1),       # unsteady morphing moment gain [N m s/rad]
    ("DUS", 3),       # its direction per axis
    # switches (1.0 on, 0.0 off)
    ("ON_AERO", 1), ("ON_GRAV", 1), ("ON_DIST", 1), ("ON_ACT", 1),
    ("ALPHA_MIN", 1), ("ALPHA_MAX", 1),  # validity range of the aerodynamic fits [rad]
    ("PHI_MAX", 1),   # gimbal-lock guard: |phi| above this stops the run [rad]
]
_offset = 0
P_SIZES = {}
for _name, _size in _names:
    globals()["P_" + _name] = _offset
    P_SIZES[_name] = _size
    _offset += _size
NP = _offset
del _names, _offset, _name, _size

# --- plant auxiliary outputs (logged each step) ------------------------------
# sat_*: deflection command at the limit or rate limiter active; rate_sat_*: rate limiter active
AUX_NAMES = ("alpha", "beta", "Mb_x", "Mb_y", "Mb_z", "Mg_x", "Mg_y", "Mg_z",
             "Msg_x", "Msg_y", "Msg_z", "d_x", "d_y", "d_z",
             "M_x", "M_y", "M_z", "delta2c_a", "delta2c_e", "delta2c_r",
             "sat_a", "sat_e", "sat_r", "alpha_valid", "rate_sat_a", "rate_sat_e", "rate_sat_r")
AUX_UNITS = ("rad", "rad") + ("N m",) * 15 + ("rad",) * 3 + ("1",) * 7
A_ALPHA, A_BETA, A_MB, A_MG, A_MSG, A_D, A_M, A_D2C, A_SAT, A_VALID, A_RSAT = 0, 1, 2, 5, 8, 11, 14, 17, 20, 23, 24
NAUX = 27
