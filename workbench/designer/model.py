"""What the browser designer computes, with no page in it: settings -> design -> views' data.

One :class:`Settings` holds the page's controls. :func:`run_design` turns it into the design that
``python -m workbench lpv design`` makes from the same values (the same specification models, the
same design cache, the same JSON), and :class:`Outcome` holds what the views show: the per-region
certificate table, the structured diagnosis of a failed design, and the schedule as a flyable
controller (:class:`lpv.controllers.lti_adapter.LtiGains`, which packs the same gains, bands and
trim table as the design). The views' data come from :func:`pole_map`, :func:`loop_views`
(python-control loops of :func:`lpv.analysis.loops.loops`) and :func:`nonlinear_run` (the paper
scenario, its metrics). :func:`config_toml` writes the design file that ``lpv design --config FILE``
reads back to the same design; :func:`command_line` is the equivalent command. The designs are the
library's own (:func:`lpv.synthesis.regional.design_regional`,
:func:`lpv.synthesis.pdlf_pipeline.design_verified_pdlf`), and :attr:`Outcome.design` keeps their
result objects. A fresh regional design solves its regions on the server's worker processes
(:mod:`workbench.designer.pool`) while they run, else in this process; the design is the same.

Units: sweep [deg], decay and eps [1/s], W_e [N m/rad], pole disk [rad/s], time [s].
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field

import numpy as np
import tomli_w

from lpv.design_config import MINIMISE
from safeio.errors import ConfigError, WorkbenchError
from safeio.json_values import strict_json
from workbench.designer import pool

__all__ = [
    "METHODS",
    "Outcome",
    "Settings",
    "command_line",
    "config_toml",
    "loop_views",
    "nonlinear_run",
    "pole_map",
    "run_design",
    "warm",
    "warm_up",
]

METHODS = ("regional", "pdlf")
#: Sweeps of the pole map [-].
POLE_SWEEPS = 21
#: Frequencies of the disk margin that :func:`lpv.analysis.loops.loops` computes (the page does not
#: show it) [-].
DISK_MARGIN_FREQUENCIES = 20
#: Samples of K(sigma) flown for a pdlf design (those of
#: :meth:`lpv.synthesis.pdlf_design.PdlfDesign.schedule_table`).
PDLF_SAMPLES = 41


@dataclass(frozen=True)
class Settings:
    """The page's controls (defaults: the ``lpv design`` defaults).

    Attributes
    ----------
    method : {"regional", "pdlf"}
    sweep_range_deg : (float, float)
        Designed sweep range [deg].
    n_regions : int
        Number of regions (regional only).
    overlap_deg : float
        Half-width of each blending band [deg] (regional only).
    gamma : str
        The level, or one of :data:`lpv.design_config.MINIMISE` to minimise it.
    decay : float
        Decay rate lambda [1/s].
    epsilon : float
        LMI strictness margin [1/s].
    W_e, W_u : float
        Weights of the attitude error [N m/rad] and of the moment [-].
    pole_disk : float or None
        Closed-loop poles in ``|s| < pole_disk`` [rad/s]; None: no disk.
    gain_bound : float or None
        Bound on the scaled gain norm; None: no bound.
    strict : bool
        One certificate shared by every region (regional only).
    rate_bound_deg_s : float
        Bound on ``|sigma_dot|`` [deg/s] (pdlf only).
    cache : bool
        Read and write the design cache (regional only).
    """

    method: str = "regional"
    sweep_range_deg: tuple[float, float] = (5.0, 25.0)
    n_regions: int = 4
    overlap_deg: float = 1.0
    gamma: str = "3.5"
    decay: float = 0.5
    epsilon: float = 1e-4
    W_e: float = 2000.0
    W_u: float = 1.0
    pole_disk: float | None = None
    gain_bound: float | None = None
    strict: bool = False
    rate_bound_deg_s: float = 10.0
    cache: bool = True

    def gamma_value(self) -> float | None:
        """The level, or None to minimise it; a ConfigError on ``gamma`` for anything else."""
        text = str(self.gamma).strip().lower()
        if text in MINIMISE:
            return None
        try:
            value = float(text)
        except ValueError:
            raise ConfigError("gamma", "must be a number > 0 or 'minimise'", self.gamma) from None
        if not (math.isfinite(value) and value > 0):
            raise ConfigError("gamma", "must be a number > 0 or 'minimise'", self.gamma)
        return value


@dataclass
class Outcome:
    """One design as the page shows it.

    Attributes
    ----------
    settings : Settings
    report : dict or None
        The ``lpv design --json`` document (None when the settings were refused).
    rows : list of dict
        Per region (or the one pdlf gain): name, status, gamma, decay [1/s], gain norm
        [N m/rad], solve time [s], message.
    usable : bool
        Certified, agreeing with the verification and stable with the actuators.
    diagnosis : list of str
        Readable lines: what was refused or why the design is not usable (solver status,
        constraint family, message).
    controller : lpv.controllers.lti_adapter.LtiGains or None
        The schedule as a flyable controller (None without a gain for every region).
    time_s : float
        Wall time of the design and its verification, as served [s].
    design : RegionalDesign or VerifiedPdlf or None
        The library's design result (:class:`lpv.synthesis.regional.RegionalDesign` or
        :class:`lpv.synthesis.pdlf_pipeline.VerifiedPdlf`), as the design functions returned it
        (None when the settings were refused).
    """

    settings: Settings
    report: dict | None = None
    rows: list = field(default_factory=list)
    usable: bool = False
    diagnosis: list = field(default_factory=list)
    controller: object = None
    time_s: float = 0.0
    design: object = None


def _overrides(s: Settings) -> dict:
    """The design-file tables of the settings (only the keys that ``lpv design`` takes)."""
    lmi = {
        "gamma": "min" if s.gamma_value() is None else s.gamma_value(),
        "decay": s.decay,
        "epsilon": s.epsilon,
    }
    if s.pole_disk is not None:
        lmi["pole_disk"] = s.pole_disk
    if s.gain_bound is not None:
        lmi["gain_bound"] = s.gain_bound
    return {
        "lpv": {
            "n_regions": s.n_regions,
            "sweep_range_deg": list(s.sweep_range_deg),
            "overlap_deg": s.overlap_deg,
            "strict": s.strict,
        },
        "lmi": lmi,
        "weights": {"W_e": s.W_e, "W_u": s.W_u},
    }


def config_toml(s: Settings) -> str:
    """The TOML design file of a regional design (``lpv design --config FILE`` reads it back).

    Parameters
    ----------
    s : Settings

    Returns
    -------
    str
        The tables ``[lpv]``, ``[lmi]``, ``[weights]`` (:mod:`lpv.design_config`).

    Raises
    ------
    ConfigError
        For ``pdlf``: ``lpv design --config`` reads regional designs only (see
        :func:`command_line`).
    """
    if s.method != "regional":
        raise ConfigError(
            "method",
            "a design file holds a regional design; the pdlf design is the command line shown",
            s.method,
        )
    tables = _overrides(s)
    header = "# lpv design file: python -m workbench lpv design --config FILE --json\n"
    return header + tomli_w.dumps(tables)


def command_line(s: Settings) -> list[str]:
    """The ``python -m workbench lpv design`` arguments of the settings.

    Parameters
    ----------
    s : Settings

    Returns
    -------
    list of str
        The arguments after ``python -m workbench``, ``--json`` included.
    """
    g = s.gamma_value()
    argv = [
        "lpv",
        "design",
        "--sweep-range",
        f"{s.sweep_range_deg[0]!r}",
        f"{s.sweep_range_deg[1]!r}",
        "--gamma",
        "min" if g is None else repr(g),
        "--decay",
        repr(s.decay),
        "--eps",
        repr(s.epsilon),
        "--W-e",
        repr(s.W_e),
        "--W-u",
        repr(s.W_u),
    ]
    if s.pole_disk is not None:
        argv += ["--pole-disk", repr(s.pole_disk)]
    if s.gain_bound is not None:
        argv += ["--gain-bound", repr(s.gain_bound)]
    if s.method == "pdlf":
        argv += ["--method", "pdlf", "--rate-bound", repr(s.rate_bound_deg_s)]
    else:
        argv += ["--regions", str(s.n_regions), "--overlap", repr(s.overlap_deg)] + (
            ["--strict"] if s.strict else []
        )
    return argv + ["--json"]


def run_design(s: Settings, on_designed=None) -> Outcome:
    """Design and verify as ``lpv design`` does; never raises for bad settings or a failed design.

    A refused setting becomes the diagnosis line ``<field>: <message>``; an uncertified or
    unverified design keeps its report and names each failing region's status and family.

    Parameters
    ----------
    s : Settings
    on_designed : callable, optional
        ``on_designed(rows, controller)``, called once a fresh regional design is solved and
        before it is verified, with the :attr:`Outcome.rows` and :attr:`Outcome.controller`
        the outcome will hold, so that a page can show them while the verification runs. Not
        called for a design from the cache or a pdlf design (those are verified as they are
        made).

    Returns
    -------
    Outcome
    """
    out = Outcome(s)
    start = time.perf_counter()
    try:
        if s.method not in METHODS:
            raise ConfigError("method", f"must be one of {list(METHODS)}", s.method)
        if s.method == "pdlf":
            _pdlf(s, out)
        else:
            _regional(s, out, on_designed)
    except WorkbenchError as err:
        out.diagnosis.append(str(err))
    out.time_s = time.perf_counter() - start
    return out


def _regional(s: Settings, out: Outcome, on_designed=None) -> None:
    from lpv.analysis.verify import verify_design
    from lpv.cache import cached_build
    from lpv.design_config import design_spec
    from lpv.synthesis.regional import design_regional
    from nonlinear.vehicle import VehicleModel

    spec = design_spec({}, _overrides(s))
    nominal = VehicleModel()

    def verify(design):
        return (
            verify_design(nominal, design)
            if all(r.synthesis.K is not None for r in design.regions)
            else None
        )

    def designed():
        # the regions are solved on the server's worker processes when it has them
        design = design_regional(nominal, spec, mapper=pool.mapper())
        if on_designed is not None:
            on_designed(_regional_rows(design), _regional_controller(nominal, spec, design))
        return design

    built = cached_build(
        "regional",
        nominal,
        spec,
        design=designed,
        verify=verify,
        keep=lambda d: d.certified,
        cache=s.cache,
    )
    design, verification = built.design, built.verification
    out.design = design
    out.report = design.as_dict()
    out.report["verification"] = verification.as_dict() if verification is not None else None
    out.report["cache"] = built.info.as_dict()
    out.rows = _regional_rows(design)
    for r in design.regions:
        syn = r.synthesis
        if not syn.certified:
            out.diagnosis.append(
                f"{syn.name}: {syn.status}"
                + (f" ({syn.family})" if syn.family else "")
                + f": {syn.message}"
            )
    _judge(out, design.certified, verification)
    out.controller = _regional_controller(nominal, spec, design)


def _regional_rows(design) -> list[dict]:
    """The certificate table's rows of a regional design (:attr:`Outcome.rows`)."""
    rows = []
    for r in design.regions:
        syn = r.synthesis
        rows.append(
            {
                "region": f"{syn.name} [{r.limits_deg[0]:g}, {r.limits_deg[1]:g}] deg",
                "status": syn.status,
                "certified": syn.certified,
                "gamma": syn.gamma,
                "decay": min((p.decay for p in syn.points), default=None)
                if syn.certified
                else None,
                "gain_norm": float(np.linalg.norm(syn.K, 2)) if syn.K is not None else None,
                "solve_time_s": syn.solve_time_s,
                "family": syn.family,
                "message": syn.message,
            }
        )
    return rows


def _regional_controller(nominal, spec, design):
    """The regional schedule as a flyable controller, or None without a gain for every region."""
    if not all(r.synthesis.K is not None for r in design.regions):
        return None
    return _gains_controller(
        nominal,
        design.gains,
        spec.boundaries_deg,
        spec.overlap_deg,
        design.trim_sigma_deg,
        design.trim_u,
        spec.attitude_deg,
    )


def _pdlf(s: Settings, out: Outcome) -> None:
    from lpv.synthesis.pdlf_pipeline import design_verified_pdlf, pdlf_spec
    from nonlinear.vehicle import VehicleModel

    spec = pdlf_spec(
        sweep_range_deg=s.sweep_range_deg,
        rate_bound_deg_s=s.rate_bound_deg_s,
        gamma=s.gamma_value(),
        decay=s.decay,
        epsilon=s.epsilon,
        pole_disk=s.pole_disk,
        gain_bound=s.gain_bound,
        W_e=s.W_e,
        W_u=s.W_u,
    )
    nominal = VehicleModel()
    verified = design_verified_pdlf(nominal, spec)
    out.design = verified
    design, syn, ver = verified.design, verified.design.result, verified.verification
    out.report = strict_json(verified.as_dict())
    norms = [] if syn.K is None else [float(np.linalg.norm(K, 2)) for K in syn.K]
    decays = [] if syn.decay is None else [float(d) for d in np.ravel(syn.decay) if np.isfinite(d)]
    out.rows.append(
        {
            "region": f"K(sigma) over {s.sweep_range_deg[0]:g}..{s.sweep_range_deg[1]:g} deg, "
            f"|sigma_dot| <= {s.rate_bound_deg_s:g} deg/s",
            "status": syn.status,
            "certified": syn.certified,
            "gamma": syn.gamma,
            "decay": min(decays, default=None),
            "gain_norm": max(norms) if norms else None,
            "solve_time_s": syn.solve_time_s,
            "family": syn.family,
            "message": syn.message,
        }
    )
    out.usable = verified.usable
    if not syn.certified:
        out.diagnosis.append(
            f"pdlf: {syn.status}" + (f" ({syn.family})" if syn.family else "") + f": {syn.message}"
        )
    elif ver is not None and not ver.stable_with_actuators:
        out.diagnosis.append(
            "unstable with the 25 Hz actuators in the loop at some sweeps: bound the gain "
            "harder or add a pole disk"
        )
    elif not out.usable:
        out.diagnosis.append(f"rate-bounded analysis: {verified.analysis.status}")
    if syn.certified:
        lo, hi = s.sweep_range_deg
        centres = np.linspace(lo, hi, PDLF_SAMPLES)
        out.controller = _gains_controller(
            nominal,
            list(design.gain_at(centres)),
            0.5 * (centres[1:] + centres[:-1]),
            0.4995 * (centres[1] - centres[0]),
            design.trim_sigma_deg,
            design.trim_u,
            spec.attitude_deg,
        )


def _judge(out: Outcome, certified: bool, verification) -> None:
    if verification is None:
        out.usable = False
        return
    if not verification.agrees:
        out.diagnosis.append(
            "verification disagrees with the certificates at "
            f"{list(verification.certificate_mismatch)} deg"
        )
    if not verification.stable_with_actuators:
        bad = verification.sigma_deg[verification.decay_with_actuators <= 0]
        out.diagnosis.append(
            f"unstable with the 25 Hz actuators in the loop at {bad.size} sweeps ({bad[0]:g}.."
            f"{bad[-1]:g} deg): the design model neglects them; bound the gain harder or add a "
            "pole disk"
        )
    out.usable = certified and verification.agrees and verification.stable_with_actuators


def _gains_controller(
    nominal, gains, boundaries_deg, overlap_deg, trim_sigma_deg, trim_u, attitude_deg
):
    """The schedule as :class:`lpv.controllers.lti_adapter.LtiGains` on the nominal model.

    The static adapter; the design's gains fly ``du = +K v``, ``sign = +1``.
    """
    from lpv.controllers.lti_adapter import LtiGains
    from nonlinear.vehicle import VehicleModel

    return LtiGains(
        VehicleModel() if nominal is None else nominal,
        gains=[np.asarray(K) for K in gains],
        sign=1,
        boundaries_deg=tuple(float(b) for b in boundaries_deg),
        overlap_deg=float(overlap_deg),
        trim_sweep_deg=tuple(float(v) for v in trim_sigma_deg),
        trim_u_Nm=np.asarray(trim_u),
        attitude_deg=tuple(attitude_deg),
    )


def pole_map(controller, sweep_range_deg, n: int = POLE_SWEEPS) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop poles of the schedule with the 25 Hz actuators in, on ``n`` frozen sweeps.

    Parameters
    ----------
    controller : lpv.controllers.lti_adapter.LtiGains
        The schedule (:attr:`Outcome.controller`).
    sweep_range_deg : (float, float)
        First and last sweep [deg].
    n : int
        Number of equally spaced sweeps.

    Returns
    -------
    sweeps : ndarray, shape (n,)
        [deg]
    poles : ndarray, shape (n, 15), complex
        [rad/s] (:func:`lpv.analysis.verify.closed_loop_with_actuators`).
    """
    from lpv.analysis.verify import closed_loop_with_actuators
    from lpv.controllers.schedule import scheduled_gain
    from lpv.linearize import design_point
    from nonlinear.vehicle import DEG

    att = np.asarray(controller.params.attitude_deg, dtype=float)
    table = controller.pack()
    sweeps = np.linspace(*sweep_range_deg, n)
    poles = []
    for s in sweeps:
        dp = design_point(controller.nominal, s, attitude_deg=att)
        poles.append(
            np.linalg.eigvals(
                closed_loop_with_actuators(controller.nominal, dp, scheduled_gain(s * DEG, table))
            )
        )
    return sweeps, np.array(poles)


def loop_views(controller, sweep_deg: float, *, omega=None, t_end_s: float = 10.0) -> dict:
    """|S|, |T| per channel, and the linear step responses, at a frozen sweep.

    Parameters
    ----------
    controller : lpv.controllers.lti_adapter.LtiGains
        The schedule (:attr:`Outcome.controller`).
    sweep_deg : float
        Frozen sweep [deg].
    omega : array_like, optional
        Frequencies of |S| and |T| [rad/s] (default 300 from 0.01 to 3162).
    t_end_s : float
        Length of the step responses [s].

    Returns
    -------
    dict
        ``omega`` [rad/s]; ``S``, ``T`` (3, n) magnitudes of the diagonal entries (loop broken
        at the plant input); ``actuator_bandwidth_rad_s``; ``t`` [s]; ``disturbance`` (3, m):
        the attitude error of each axis [deg] after a 100 N m step of the moment disturbance on
        that axis; ``command`` (3, m): each attitude's response to a unit step of its command
        [-]; ``margins`` (:class:`lpv.analysis.margins.ChannelMargins` per channel); ``stable``.
    """
    import control

    from lpv.analysis.loops import loops
    from nonlinear.vehicle import DEG

    # loops() also computes the disk margin, which the page does not show: on the coarsest grid
    lp = loops(controller, float(sweep_deg), omega=np.logspace(-2, 3, DISK_MARGIN_FREQUENCIES))
    omega = np.logspace(-2, 3.5, 300) if omega is None else np.asarray(omega, dtype=float)
    S = np.abs(lp.S(1j * omega))
    T = np.abs(lp.T(1j * omega))
    t = np.linspace(0.0, t_end_s, 501)
    dist = control.step_response(lp.disturbance_to_error, t)
    cmd = control.step_response(lp.command_response, t)
    return {
        "omega": omega,
        "S": np.array([S[i, i] for i in range(3)]),
        "T": np.array([T[i, i] for i in range(3)]),
        "actuator_bandwidth_rad_s": lp.actuator_bandwidth_rad_s,
        "t": t,
        "disturbance": np.array([dist.outputs[i, i] * 100.0 / DEG for i in range(3)]),
        "command": np.array([cmd.outputs[i, i] for i in range(3)]),
        "margins": lp.margins,
        "stable": lp.stable,
    }


def nonlinear_run(controller) -> dict:
    """The paper scenario flown by the schedule: the run and its metrics (divergence caught).

    Parameters
    ----------
    controller : nonlinear.controllers.base.Controller
        The schedule (:attr:`Outcome.controller`).

    Returns
    -------
    dict
        ``result`` (:class:`nonlinear.result.SimResult` or None), ``metrics``
        (:func:`analysis.metrics.method_metrics` or None), ``message`` (why there is no run),
        ``wall_time_s`` [s].
    """
    from analysis.metrics import method_metrics
    from analysis.runs import simulate_quietly
    from hmv import paper

    start = time.perf_counter()
    outcome = simulate_quietly(paper(), controller)
    result = outcome.result
    if result is None:
        return {
            "result": None,
            "metrics": None,
            "message": outcome.message,
            "wall_time_s": time.perf_counter() - start,
        }
    return {
        "result": result,
        "metrics": method_metrics(result),
        "message": None,
        "wall_time_s": time.perf_counter() - start,
    }


#: the default design and its views' data, once :func:`warm_up` has made them (see :func:`warm`)
_WARM: dict = {}


def warm_up(sweep_deg: float = 15.0) -> float:
    """Design the default settings once and compute every view's data, before a page asks for them.

    The first design of a process imports the solvers and loads the compiled plant functions
    (tens of seconds under load); done at start, a page's first design is an answer from the
    design cache in a warm process. A usable default design is kept with its views' data
    (:func:`warm`), so that a new page can show it as it opens. With the server's worker
    processes running, each of them also solves every region of the default design
    (:func:`_warm_workers`).

    Parameters
    ----------
    sweep_deg : float
        The frozen sweep of the loops and linear responses [deg].

    Returns
    -------
    float
        Wall time of the warm-up [s].
    """
    start = time.perf_counter()
    settings = Settings()
    outcome = run_design(settings)
    _warm_workers(settings)
    if outcome.controller is not None:
        poles = pole_map(outcome.controller, outcome.settings.sweep_range_deg)
        loops = loop_views(outcome.controller, sweep_deg)
        run = nonlinear_run(outcome.controller)
        if outcome.usable:
            _WARM.update(
                settings=settings,
                outcome=outcome,
                poles=poles,
                sweep_deg=sweep_deg,
                loops=loops,
                run=run,
            )
    return time.perf_counter() - start


def _warm_workers(settings: Settings) -> None:
    """Have every worker process solve every region of the design of ``settings``.

    A worker builds the LMI problem of each size it solves once and keeps it
    (:data:`lpv.synthesis.lmi_problem.COMPILED`). Without this, the first fresh design after
    the server starts waits for its workers to build those of the default sizes (about 0.4 s a
    region); a change of gamma, the decay rate or another value keeps the sizes. The design
    itself is the default one again, and is not kept.
    """
    if not pool.workers():
        return
    from lpv.design_config import design_spec
    from lpv.synthesis.regional import design_regional
    from nonlinear.vehicle import VehicleModel

    design_regional(
        VehicleModel(),
        design_spec({}, _overrides(settings)),
        mapper=lambda function, items: pool.on_every_worker(function, items)[0],
    )


def warm(settings: Settings) -> dict | None:
    """The views' data of the default design made by :func:`warm_up`, for these settings.

    Parameters
    ----------
    settings : Settings
        A page's controls.

    Returns
    -------
    dict or None
        ``outcome`` (:class:`Outcome`, a copy per call), ``poles`` (:func:`pole_map`),
        ``sweep_deg`` [deg], ``loops`` (:func:`loop_views` at that sweep) and ``run``
        (:func:`nonlinear_run`); None before :func:`warm_up`, or for other settings.
    """
    if not _WARM or _WARM["settings"] != settings:
        return None
    kept = dict(_WARM)
    # each page keeps its own outcome: its controller is flown and linearised by that page only
    kept["outcome"] = copy.deepcopy(_WARM["outcome"])
    return kept
