"""Settings of the paper report (the ``[report]`` table of a configuration file)."""

from __future__ import annotations

from pydantic import Field, field_validator

from hmv.registry import REGISTRY
from safeio.description import Description


class ReportSettings(Description):
    """What the paper report runs.

    Defaults: the full report; :meth:`quick` a short one for tests.
    """

    methods: tuple[str, ...] = Field(
        ("ptadp", "lpv_ref9", "esoft"), description="methods overlaid in figures 3-14"
    )
    study_methods: tuple[str, ...] = Field(
        ("ptadp", "lpv_ref9", "esoft", "lqr"), description="methods of the study pages"
    )
    T_c_grid_s: tuple[float, ...] = Field(
        (0.5, 1.0, 1.5, 2.0, 2.5, 3.0), description="prescribed times of the T_c study [s]"
    )
    initial_offsets_deg: tuple[float, ...] = Field(
        (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0),
        description=(
            "initial attitude offsets of claim C4 (roll and yaw; pitch as far as alpha stays in "
            "the fits) [deg]"
        ),
    )
    lemma1_T_c_s: tuple[float, ...] = Field(
        (0.5, 1.5, 3.0), description="prescribed times of the Lemma 1 check [s]"
    )
    lemma1_V0_min_exp: float = Field(
        -6.0, ge=-10.0, le=0.0, description="smallest V0 = 10^x of the Lemma 1 check"
    )
    lemma1_V0_max_exp: float = Field(
        4.0, ge=0.0, le=8.0, description="largest V0 = 10^x of the Lemma 1 check"
    )
    lemma1_points: int = Field(21, ge=2, le=500, description="V0 values per T_c")
    bandwidth_sweeps_deg: tuple[float, ...] = Field(
        (5.0, 15.0, 25.0),
        description=(
            "frozen sweeps of the bandwidth study: both ends and the middle of the designed range "
            "[deg]"
        ),
    )
    bandwidth_amplitudes_Nm: tuple[float, ...] = Field(
        (5.0, 20.0),
        description="moments injected at the plant input by the bandwidth measurement [N m]",
    )
    bandwidth_points: int = Field(
        12, ge=3, le=60, description="frequencies per channel of the bandwidth measurement"
    )
    bandwidth_frequency_range: tuple[float, float] = Field(
        (5.0, 500.0),
        description="lowest and highest frequency of the bandwidth measurement [rad/s]",
    )
    bandwidth_settle_s: float = Field(
        3.0, ge=0.0, le=60.0, description="transient discarded per bandwidth run [s]"
    )
    bandwidth_periods: int = Field(
        10, ge=10, le=1000, description="fewest whole periods fitted per bandwidth run"
    )
    bandwidth_min_window_s: float = Field(
        4.0, ge=0.0, le=600.0, description="shortest window fitted per bandwidth run [s]"
    )
    bandwidth_ratio_max: float = Field(
        0.2,
        gt=0.0,
        le=1.0,
        description=(
            "engineering row E1, a design guideline beside claim C5: maximum closed-loop / "
            "actuator bandwidth ratio"
        ),
    )
    bandwidth_variation_max: float = Field(
        0.1, gt=0.0, le=1.0, description="claim C5: maximum relative variation over the sweep grid"
    )
    montecarlo_runs: int = Field(
        200, ge=0, le=100_000, description="Monte Carlo runs per method (0: skip)"
    )
    bootstrap_resamples: int = Field(
        2000,
        ge=100,
        le=100_000,
        description="bootstrap resamples of each Monte Carlo percentile's interval",
    )
    comparison_points: int = Field(
        8, ge=2, le=200, description="knob values per tuning family of the Pareto study"
    )
    comparison_rtol: float = Field(
        0.02, gt=0.0, le=1.0, description="relative knob tolerance of the matched-member search"
    )
    sweep_rate_durations_s: tuple[float, ...] = Field(
        (10.0, 2.0, 1.0, 1e-3),
        description=(
            "sweep-command durations of the sweep-rate study: the paper's, faster, and a step [s]"
        ),
    )
    sweep_rate_grid_points: int = Field(
        9, ge=2, le=60, description="analysis sweeps of each schedule's sweep-rate certificate"
    )
    pdlf_points: int = Field(
        9,
        ge=2,
        le=60,
        description="design sweeps of the rate-bounded design pdlf in the sweep-rate study",
    )
    margin_run_s: float = Field(
        8.0,
        gt=0.0,
        le=120.0,
        description="run length of the simulated delay and upward gain margins [s]",
    )
    margin_slow_run_s: float = Field(
        40.0,
        gt=0.0,
        le=600.0,
        description="run length of the simulated downward gain margins (slow loops) [s]",
    )
    margin_delay_tolerance_s: float = Field(
        5e-4, gt=0.0, le=0.1, description="bisection tolerance of the simulated delay margins [s]"
    )
    margin_gain_tolerance_db: float = Field(
        0.1, gt=0.0, le=10.0, description="bisection tolerance of the simulated gain margins [dB]"
    )
    seed: int = Field(2026, ge=0, description="seed of the Monte Carlo study")
    workers: int | None = Field(
        None, ge=1, le=256, description="processes of the Monte Carlo study (default: all cores)"
    )

    @field_validator("methods", "study_methods")
    @classmethod
    def _known(cls, names):
        for name in names:
            if name not in REGISTRY:
                raise ValueError(f"unknown controller {name!r}, expected one of {sorted(REGISTRY)}")
        if len(set(names)) != len(names):
            raise ValueError("methods must not repeat")
        if "ptadp" not in names:  # every claim and study compares with the paper's method
            raise ValueError("must include 'ptadp', the paper's method")
        return names

    @field_validator(
        "T_c_grid_s",
        "lemma1_T_c_s",
        "initial_offsets_deg",
        "bandwidth_sweeps_deg",
        "sweep_rate_durations_s",
        "bandwidth_amplitudes_Nm",
        "bandwidth_frequency_range",
    )
    @classmethod
    def _positive(cls, values):
        if not values or min(values) <= 0.0:
            raise ValueError("must be a non-empty list of positive numbers")
        return values

    def quick(self) -> ReportSettings:
        """A short configuration for tests (same code paths, coarse grids).

        Each study runs its own code on fewer or shorter cases: each tuning family at its knob's
        two ends with a matching search to a knob tolerance of 100 %, one sweep rate (1 s), the
        simulated margins bisected to 50 ms and 10 dB on 2 s runs (5 s for the downward gain).
        """
        return self.model_copy(
            update={
                "T_c_grid_s": (1.0, 2.0),
                "initial_offsets_deg": (1.0, 10.0),
                "lemma1_T_c_s": (1.5,),
                "lemma1_points": 5,
                "bandwidth_sweeps_deg": (10.0, 20.0),
                "bandwidth_points": 5,
                "bandwidth_frequency_range": (20.0, 300.0),
                "bandwidth_min_window_s": 1.0,
                "montecarlo_runs": min(self.montecarlo_runs, 4),
                "bootstrap_resamples": 200,
                "comparison_points": 2,
                "comparison_rtol": 1.0,
                "sweep_rate_durations_s": (1.0,),
                "margin_delay_tolerance_s": 0.05,
                "margin_gain_tolerance_db": 10.0,
                "sweep_rate_grid_points": 2,
                "pdlf_points": 2,
                "margin_run_s": 2.0,
                "margin_slow_run_s": 5.0,
            }
        )

    def matched_methods(self) -> list[str]:
        """The families the Pareto study matches, in registry order (none: no baseline studied).

        Every registered controller with a tuning family (its class declares a ``tuning`` knob,
        :func:`hmv.registry.tunable_controllers`) but the reference, except a default study
        method these settings leave out: the studied baselines, and those the fair comparison
        alone flies (``pdlf``, ``lpv_of``).

        Returns
        -------
        list of str
            Registry names.
        """
        from analysis.comparison import REFERENCE
        from hmv.registry import tunable_controllers

        default = type(self).model_fields["study_methods"].default
        tunable = [m for m in tunable_controllers() if m != REFERENCE]
        if not any(m in self.study_methods for m in tunable):
            return []
        return [m for m in tunable if m in self.study_methods or m not in default]

    def margin_methods(self) -> list[str]:
        """The methods of the margins table: the study methods but ``pd``, then the matched ones.

        Returns
        -------
        list of str
            Registry names (:meth:`matched_methods` after the study methods).
        """
        measured = [m for m in self.study_methods if m != "pd"]
        return list(dict.fromkeys(measured + self.matched_methods()))

    def studied_only(self, methods) -> list[str]:
        """The methods that the studies fly and the paper runs ``methods`` do not, but ``pdlf``
        (which the report designs with the paper runs' controllers).

        Parameters
        ----------
        methods : sequence of str
            The paper runs' methods.

        Returns
        -------
        list of str
            Registry names (of :meth:`margin_methods`, which every studied family is in).
        """
        return [m for m in self.margin_methods() if m not in methods and m != "pdlf"]

    def margin_spec(self):
        """The :class:`analysis.simulated_margins.MarginSpec` of these settings."""
        from analysis.simulated_margins import MarginSpec

        return MarginSpec(
            delay_tolerance_s=self.margin_delay_tolerance_s,
            gain_tolerance_db=self.margin_gain_tolerance_db,
            duration_s=self.margin_run_s,
            slow_duration_s=self.margin_slow_run_s,
        )

    def implementation_margin_spec(self):
        """The :class:`analysis.simulated_margins.MarginSpec` of the implementation study.

        The study's own :data:`analysis.implementation_study.MARGINS`, bisected no finer and run
        no longer than these settings' simulated margins ask (``margin_delay_tolerance_s``,
        ``margin_gain_tolerance_db``, ``margin_run_s``, ``margin_slow_run_s``): the study's
        spec itself with the default settings, coarse grids and short runs with :meth:`quick`.
        """
        from analysis.implementation_study import MARGINS

        return MARGINS.model_copy(
            update={
                "delay_tolerance_s": max(MARGINS.delay_tolerance_s, self.margin_delay_tolerance_s),
                "gain_tolerance_db": max(MARGINS.gain_tolerance_db, self.margin_gain_tolerance_db),
                "duration_s": min(MARGINS.duration_s, self.margin_run_s),
                "slow_duration_s": min(MARGINS.slow_duration_s, self.margin_slow_run_s),
            }
        )

    def bandwidth_spec(self):
        """The :class:`analysis.bandwidth.BandwidthSpec` of these settings.

        Its sweep is set per point.
        """
        from analysis.bandwidth import BandwidthSpec

        lo, hi = self.bandwidth_frequency_range
        return BandwidthSpec(
            amplitudes_Nm=self.bandwidth_amplitudes_Nm,
            frequency_min_rad_s=lo,
            frequency_max_rad_s=hi,
            points=self.bandwidth_points,
            settle_s=self.bandwidth_settle_s,
            periods=self.bandwidth_periods,
            min_window_s=self.bandwidth_min_window_s,
        )
