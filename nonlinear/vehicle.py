"""The vehicle description (:ref:`model`): every number a named, documented default.

:class:`VehicleModel` is what users and controllers read and configure; its
:meth:`~VehicleModel.pack` produces the flat parameter array ``p`` (layout in
:mod:`nonlinear.layout`) that the compiled plant functions read. The same class
describes the plant's *true* model and each controller's *nominal* one;
:class:`Mismatch` turns a nominal model into a mismatched plant.

Reconstructions (:ref:`model-reconstructions` says which numbers are ours, not the paper's): the
wing geometry, fuselage mass, reference dimensions, sweep dependence of the
aerodynamics, sweep-mechanism dynamics and the disturbance model.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator

from nonlinear import aero
from nonlinear import layout as L
from nonlinear.atmosphere import G0, standard_atmosphere
from safeio.description import Description, entries

DEG = math.pi / 180.0


class Mismatch(Description):
    """Plant-versus-nominal factors (1.0: the plant is the nominal model).

    ``Cm_alpha`` scales the slope of ``C_m0(alpha)`` about the initial angle
    of attack (the value there is kept); the other aerodynamic factors scale
    their whole coefficient; ``inertia`` scales the total inertia at the
    initial sweep (through the fuselage); ``effectiveness`` scales all three
    surface gains.
    """

    inertia: float = Field(
        1.0,
        ge=0.1,
        le=10.0,
        description="total inertia factor (a tenth to ten times the model's) [-]",
    )
    Cm_alpha: float = Field(1.0, ge=-10.0, le=10.0, description="C_m alpha-slope factor [-]")
    effectiveness: float = Field(
        1.0,
        ge=0.1,
        le=10.0,
        description="control effectiveness factor (below a tenth "
        "the surfaces no longer control the vehicle, as MIN_EFFECTIVENESS_FACTOR) [-]",
    )
    Cl_beta: float = Field(1.0, ge=-10.0, le=10.0, description="C_l sideslip-derivative factor [-]")
    Cl_p: float = Field(1.0, ge=-10.0, le=10.0, description="C_l roll-damping factor [-]")
    Cl_r: float = Field(1.0, ge=-10.0, le=10.0, description="C_l yaw-rate factor [-]")
    Cm_q: float = Field(1.0, ge=-10.0, le=10.0, description="C_m pitch-damping factor [-]")
    Cn_beta: float = Field(1.0, ge=-10.0, le=10.0, description="C_n sideslip-derivative factor [-]")
    Cn_p: float = Field(1.0, ge=-10.0, le=10.0, description="C_n roll-rate factor [-]")
    Cn_r: float = Field(1.0, ge=-10.0, le=10.0, description="C_n yaw-damping factor [-]")

    @classmethod
    def paper(cls) -> Mismatch:
        """The paper scenario's mismatch (:ref:`model-mismatch`).

        Plant C_m_alpha +20 %, effectiveness -10 %, J +5 %.
        """
        return cls(inertia=1.05, Cm_alpha=1.2, effectiveness=0.9)


class VehicleModel(Description):
    """Variable-sweep hypersonic vehicle (:ref:`model`), SI units unless the name says ``_deg``.

    Mass properties: total inertia ``J0`` at the initial sweep ``sweep0_deg``
    (the paper's diag(90, 200, 200) kg m^2, ``J_xz`` optional); the fuselage
    inertia is derived so that the total matches. Each wing: mass ``m1`` [kg]
    pivoting at ``(x_pivot, +-y_pivot, 0)`` [m], centre of mass ``l_wing`` [m]
    along the wing, a slender rod of length ``2 l_wing``.
    """

    # mass properties
    J0: entries(3, gt=0.0, le=1e5) = Field(
        (90.0, 200.0, 200.0), description="total principal inertia at sweep0 [kg m^2]"
    )
    J_xz: float = Field(
        0.0, ge=-50.0, le=50.0, description="total product of inertia J_xz [kg m^2]"
    )
    m0: float = Field(340.0, gt=0.0, le=1e5, description="fuselage mass [kg]")
    m1: float = Field(20.0, gt=0.0, le=1e4, description="one wing's mass [kg]")
    x_pivot: float = Field(0.0, ge=-10.0, le=10.0, description="wing pivot x [m]")
    y_pivot: float = Field(0.25, ge=0.0, le=10.0, description="wing pivot |y| [m]")
    l_wing: float = Field(0.6, gt=0.0, le=10.0, description="pivot to wing centre of mass [m]")
    sweep0_deg: float = Field(
        10.0, ge=0.0, le=60.0, description="sweep at which O is the centre of mass and J = J0 [deg]"
    )
    # flight condition
    altitude_m: float = Field(35_000.0, ge=0.0, le=86_000.0, description="altitude [m]")
    mach: float = Field(8.0, ge=4.0, le=24.0, description="Mach number (fits valid for M > 4) [-]")
    heading_deg: float = Field(
        0.0, ge=-180.0, le=180.0, description="inertial heading of the velocity [deg]"
    )
    initial_alpha_deg: float = Field(
        10.15,
        ge=-20.0,
        le=40.0,
        description="angle of attack about which Mismatch.Cm_alpha scales the slope [deg]",
    )
    S_ref: float = Field(0.17, gt=0.0, le=1e3, description="reference area (reconstruction) [m^2]")
    c_ref: float = Field(1.0, gt=0.0, le=100.0, description="reference chord (reconstruction) [m]")
    b_ref: float = Field(0.75, gt=0.0, le=100.0, description="reference span (reconstruction) [m]")
    # sweep dependence of the aerodynamics (reconstruction), s = (delta_1 - sweep0) / sweep_unit
    sweep_unit_deg: float = Field(10.0, gt=0.0, le=60.0, description="sweep change for s = 1 [deg]")
    km_slope: float = Field(0.5, ge=-1.0, le=5.0, description="k_m = 1 + km_slope s [-]")
    dCm0_slope: float = Field(-0.002, ge=-0.1, le=0.1, description="Delta C_m0 = dCm0_slope s [-]")
    # control surfaces (virtual)
    surface_limit_deg: float = Field(
        20.0, gt=0.0, le=60.0, description="deflection limit |delta_2| [deg]"
    )
    surface_moment_max: entries(3, ge=1.0, le=1e5) = Field(
        (250.0, 250.0, 250.0),
        description="moment at the deflection limit at sweep0, per axis "
        "(from 1 N m, a surface that still moves the vehicle, to 1e5 N m, 400 times "
        "the paper's 250; the allocation divides by it) [N m]",
    )
    effectiveness_slope: float = Field(
        -0.1, ge=-0.9, le=1.0, description="effectiveness factor 1 + slope s [-]"
    )
    surface_rate_limit_deg_s: float = Field(
        math.inf,
        ge=1.0,
        allow_inf_nan=True,
        description="surface rate limit R "
        "(inf: none, the paper's idealisation; realistic for this actuator class: "
        "nonlinear.scenario.REALISTIC_SURFACE_RATE_LIMIT_DEG_S = 400; below 1 deg/s "
        "a surface does not cross its range within a run) [deg/s]",
    )
    actuator_freq_hz: float = Field(
        25.0, gt=0.0, le=500.0, description="surface actuator natural frequency [Hz]"
    )
    actuator_damping: float = Field(
        0.7, gt=0.0, le=5.0, description="surface actuator damping ratio [-]"
    )
    sweep_freq_hz: float = Field(
        0.5, gt=0.0, le=50.0, description="sweep mechanism natural frequency [Hz] (reconstruction)"
    )
    sweep_damping: float = Field(
        0.7, gt=0.0, le=5.0, description="sweep mechanism damping ratio [-]"
    )
    # disturbances (reconstruction)
    d_amplitude: entries(3, ge=0.0, le=1e4) = Field(
        (10.0, 20.0, 15.0), description="external disturbance amplitudes [N m]"
    )
    d_freq: entries(3, ge=0.0, le=1000.0) = Field(
        (0.5 * math.pi, 0.4 * math.pi, 0.3 * math.pi),
        description="external disturbance frequencies [rad/s]",
    )
    d_phase: entries(3, ge=-2.0 * math.pi, le=2.0 * math.pi) = Field(
        (0.0, 0.5, 1.0), description="external disturbance phases [rad]"
    )
    K_us: float = Field(
        1000.0, ge=0.0, le=1e6, description="unsteady morphing moment gain [N m s/rad]"
    )
    us_direction: entries(3, ge=-10.0, le=10.0) = Field(
        (0.2, 1.0, 0.3), description="unsteady moment direction per axis [-]"
    )
    # aerodynamic coefficient factors (1: the winged-cone fit)
    mismatch: Mismatch = Field(
        default_factory=Mismatch, description="coefficient factors of this model"
    )
    # switches
    aerodynamics: bool = Field(
        True, description="aerodynamic moments on (off: the idealised setting of Theorem 3)"
    )
    gravity_moment: bool = Field(
        True, description="moment of gravity about the shifted centre of mass on"
    )
    disturbance: bool = Field(True, description="external disturbance moments on")
    actuators: bool = Field(True, description="False: ideal surfaces (no lag, no limit)")
    pitch_limit_deg: float = Field(
        85.0, gt=0.0, lt=90.0, description="gimbal-lock guard on |phi| [deg]"
    )

    @model_validator(mode="after")
    def _check_inertia(self):
        jx, jy, jz = self.J0
        if min(self.J0) <= 0.0:
            raise ValueError(f"J0: every principal inertia must be > 0 kg m^2 (got {self.J0})")
        if not (jx + jy >= jz and jy + jz >= jx and jx + jz >= jy):
            raise ValueError(
                f"J0: principal inertias must satisfy the triangle inequality (got {self.J0})"
            )
        if self.J_xz**2 >= jx * jz:
            raise ValueError(
                f"J_xz: |J_xz| must be < sqrt(Jx Jz) = {math.sqrt(jx * jz):.4g} (got {self.J_xz})"
            )
        jf = self.fuselage_inertia()
        if np.any(np.linalg.eigvalsh(jf) <= 0.0):
            raise ValueError(
                "J0: the wings alone exceed this total inertia; the fuselage inertia would not be "
                "positive definite"
            )
        return self

    # --- derived quantities -------------------------------------------------
    @property
    def flight(self) -> dict:
        """Flight condition: density, speed of sound, airspeed V, dynamic pressure."""
        atm = standard_atmosphere(self.altitude_m)
        v = self.mach * atm.speed_of_sound_m_s
        return {
            "rho": atm.density_kg_m3,
            "a": atm.speed_of_sound_m_s,
            "V": v,
            "qbar": 0.5 * atm.density_kg_m3 * v * v,
        }

    def wing_inertia(self, sweep_rad: float) -> np.ndarray:
        """Both wings' inertia about O at a sweep angle [kg m^2] (Python reference)."""
        s1x = self.x_pivot - self.l_wing * math.sin(sweep_rad)
        s1y = self.y_pivot + self.l_wing * math.cos(sweep_rad)
        i_rod = self.m1 * (2.0 * self.l_wing) ** 2 / 12.0
        j1x = self.m1 * s1y**2 + i_rod * math.cos(sweep_rad) ** 2
        j1y = self.m1 * s1x**2 + i_rod * math.sin(sweep_rad) ** 2
        return 2.0 * np.diag([j1x, j1y, j1x + j1y])

    def fuselage_inertia(self) -> np.ndarray:
        """Fuselage inertia about O [kg m^2], chosen so that the total at sweep0 is J0."""
        total = np.diag(self.J0).astype(float)
        total[0, 2] = total[2, 0] = -self.J_xz
        factor = self.mismatch.inertia
        return factor * total - self.wing_inertia(self.sweep0_deg * DEG)

    def replace(self, **fields) -> VehicleModel:
        """A validated copy with some fields changed.

        A bad value is a ConfigError on ``vehicle.<field>``.
        """
        return self._validated({**self.model_dump(), **fields}, "vehicle")

    def with_mismatch(self, mismatch: Mismatch) -> VehicleModel:
        """The plant that differs from this nominal model by ``mismatch``."""
        return self.replace(mismatch=mismatch.model_dump())

    # --- compute layer --------------------------------------------------------
    def pack(self) -> np.ndarray:
        """The flat float64 parameter array ``p`` of :mod:`nonlinear.layout`."""
        p = np.zeros(L.NP)
        f = self.flight
        mm = self.mismatch
        sweep0 = self.sweep0_deg * DEG
        s1x0 = self.x_pivot - self.l_wing * math.sin(sweep0)
        p[L.P_JF : L.P_JF + 9] = self.fuselage_inertia().ravel()
        p[L.P_M0], p[L.P_M1] = self.m0, self.m1
        p[L.P_XP], p[L.P_YP], p[L.P_LW] = self.x_pivot, self.y_pivot, self.l_wing
        p[L.P_IROD] = self.m1 * (2.0 * self.l_wing) ** 2 / 12.0
        p[L.P_S0X] = -2.0 * s1x0 * self.m1 / self.m0
        p[L.P_S0Z] = 0.0
        p[L.P_GRAV] = G0
        p[L.P_SWEEP_REF], p[L.P_SWEEP_UNIT] = sweep0, self.sweep_unit_deg * DEG
        p[L.P_VEL], p[L.P_QBAR] = f["V"], f["qbar"]
        p[L.P_SREF], p[L.P_CREF], p[L.P_BREF] = self.S_ref, self.c_ref, self.b_ref
        h = self.heading_deg * DEG
        p[L.P_HEAD : L.P_HEAD + 3] = (math.cos(h), math.sin(h), 0.0)
        factors = {
            "CLB": mm.Cl_beta,
            "CLP": mm.Cl_p,
            "CLR": mm.Cl_r,
            "CMQ": mm.Cm_q,
            "CNB": mm.Cn_beta,
            "CNP": mm.Cn_p,
            "CNR": mm.Cn_r,
        }
        names = {
            "CLB": "Cl_beta",
            "CLP": "Cl_p",
            "CLR": "Cl_r",
            "CM0": "Cm_0",
            "CMQ": "Cm_q",
            "CNB": "Cn_beta",
            "CNP": "Cn_p",
            "CNR": "Cn_r",
        }
        for key, name in names.items():
            poly = aero.alpha_polynomial(name, self.mach)
            if key == "CM0":
                # scale the slope about the initial angle of attack, keep the value there
                a0 = self.initial_alpha_deg
                value0 = np.polynomial.polynomial.polyval(a0, poly)
                poly = mm.Cm_alpha * poly
                poly[0] += (1.0 - mm.Cm_alpha) * value0
            else:
                poly = factors[key] * poly
            off = getattr(L, "P_" + key)
            p[off : off + 6] = poly
        p[L.P_KM_SLOPE], p[L.P_DCM0_SLOPE] = self.km_slope, self.dCm0_slope
        limit = self.surface_limit_deg * DEG
        p[L.P_G0 : L.P_G0 + 3] = mm.effectiveness * np.asarray(self.surface_moment_max) / limit
        p[L.P_GEFF_SLOPE] = self.effectiveness_slope
        p[L.P_D2MAX] = limit
        p[L.P_D2RATE] = self.surface_rate_limit_deg_s * DEG
        p[L.P_W2], p[L.P_Z2] = 2.0 * math.pi * self.actuator_freq_hz, self.actuator_damping
        p[L.P_W1], p[L.P_Z1] = 2.0 * math.pi * self.sweep_freq_hz, self.sweep_damping
        p[L.P_DAMP : L.P_DAMP + 3] = self.d_amplitude
        p[L.P_DFREQ : L.P_DFREQ + 3] = self.d_freq
        p[L.P_DPHASE : L.P_DPHASE + 3] = self.d_phase
        p[L.P_KUS] = self.K_us
        p[L.P_DUS : L.P_DUS + 3] = self.us_direction
        p[L.P_ON_AERO], p[L.P_ON_GRAV] = float(self.aerodynamics), float(self.gravity_moment)
        p[L.P_ON_DIST], p[L.P_ON_ACT] = float(self.disturbance), float(self.actuators)
        p[L.P_ALPHA_MIN], p[L.P_ALPHA_MAX] = (v * DEG for v in aero.ALPHA_VALID_DEG)
        p[L.P_PHI_MAX] = self.pitch_limit_deg * DEG
        return p
