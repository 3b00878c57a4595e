"""Offsets into the packed arrays of compiled code: GENERATED, do not edit.

Written by ``python -m nonlinear.packed_arrays --write``
from the declarations in :mod:`nonlinear.packed_arrays`; edit those and run the command again.
"""

# plant state x
OM = 0
W = 3
D1 = 6
D1D = 7
D2 = 8
D2D = 11
NX = 14

# measurement y
Y_OM = 0
Y_W = 3
Y_D1 = 6
Y_D1D = 7
Y_D2 = 8
Y_OMC = 11
Y_DOMC = 14
Y_DDOMC = 17
Y_D1C = 20
Y_D1CD = 21
NY = 22

# guidance command parameters
R_C0 = 0
R_AMP = 3
R_FREQ = 6
R_PHASE = 9
R_SW_START = 12
R_SW_END = 13
R_SW_T0 = 14
R_SW_DUR = 15
NR = 16

# vehicle model parameters p
P_JF = 0
P_M0 = 9
P_M1 = 10
P_XP = 11
P_YP = 12
P_LW = 13
P_IROD = 14
P_S0X = 15
P_S0Z = 16
P_GRAV = 17
P_SWEEP_REF = 18
P_SWEEP_UNIT = 19
P_VEL = 20
P_QBAR = 21
P_SREF = 22
P_CREF = 23
P_BREF = 24
P_HEAD = 25
P_CLB = 28
P_CLP = 34
P_CLR = 40
P_CM0 = 46
P_CMQ = 52
P_CNB = 58
P_CNP = 64
P_CNR = 70
P_KM_SLOPE = 76
P_DCM0_SLOPE = 77
P_G0 = 78
P_GEFF_SLOPE = 81
P_D2MAX = 82
P_D2RATE = 83
P_W2 = 84
P_Z2 = 85
P_W1 = 86
P_Z1 = 87
P_DAMP = 88
P_DFREQ = 91
P_DPHASE = 94
P_KUS = 97
P_DUS = 98
P_ON_AERO = 101
P_ON_GRAV = 102
P_ON_DIST = 103
P_ON_ACT = 104
P_ALPHA_MIN = 105
P_ALPHA_MAX = 106
P_PHI_MAX = 107
NP = 108

# plant auxiliary outputs
A_ALPHA = 0
A_BETA = 1
A_MB = 2
A_MG = 5
A_MSG = 8
A_D = 11
A_M = 14
A_D2C = 17
A_SAT = 20
A_VALID = 23
A_RSAT = 24
NAUX = 27

# flight-computer parameters
FC_SAMPLE_STEPS = 0
FC_DISCRETE = 1
FC_DELAY_STEPS = 2
FC_SENSED = 3
FC_ATT_QUANTUM = 4
FC_RATE_QUANTUM = 5
FC_PERTURBED = 6
FC_GAIN = 7
FC_CMD_DELAY_STEPS = 10
FC_CMD_REFERENCE = 13
NFC = 16

# guard settings
G_ALPHA = 0
G_RATES = 1
G_RATES_MAX = 2
G_ATTITUDE = 3
G_ATTITUDE_MAX = 4
NG = 5

# guard-log columns
GL_FIRST_STEP = 0
GL_FIRST_VALUE = 1
GL_WORST_VALUE = 2
GL_WORST_EXCESS = 3
GL_STEPS = 4
NGL = 5

# streamed metrics: per-channel accumulator columns
C_PEAK = 0
C_EFFORT = 1
C_ENERGY = 3
C_CHATTER = 5
C_SAT = 7
C_PREV_ABS = 9
C_PREV_SQ = 10
C_PREV_U = 11
C_PREV_ON = 12
C_SETTLE = 13

# streamed metrics: whole-run accumulator entries
T_SAT = 0
T_PREV_ON = 2
T_PREV_T = 3
T_COUNT = 4
T_SLOT = 5
N_TOTAL = 6

# pd: signals sig
PD_S_E1 = 0
PD_NSIG = 3

# esoft: controller states xc
ESOFT_X_A1 = 0
ESOFT_X_A2 = 3
ESOFT_X_ZO1 = 6
ESOFT_X_ZO2 = 9
ESOFT_X_B1 = 12
ESOFT_X_B2 = 15
ESOFT_X_ZW1 = 18
ESOFT_X_ZW2 = 21
ESOFT_NXC = 24

# esoft: signals sig
ESOFT_S_OMC = 0
ESOFT_S_EW = 3
ESOFT_S_DHAT = 6
ESOFT_NSIG = 9

# ptadp: controller states xc
PTADP_X_LAM = 0
PTADP_X_WA = 3
PTADP_X_WC = 18
PTADP_X_Z = 33
PTADP_X_MF = 36
PTADP_NXC = 39

# ptadp: signals sig
PTADP_S_S = 0
PTADP_S_CHI = 3
PTADP_S_V = 6
PTADP_S_MRL = 9
PTADP_S_URL = 12
PTADP_S_US = 15
PTADP_S_UPS = 18
PTADP_S_HJB = 19
PTADP_S_NWA = 20
PTADP_S_NWC = 21
PTADP_NSIG = 22

# lpv_ref9, lqr: controller states xc
LPV_X_XI = 0
LPV_NXC = 3

# lpv_ref9, lqr: signals sig
LPV_S_SIGMA = 0
LPV_S_UFF = 1
LPV_S_UFB = 4
LPV_NSIG = 7
