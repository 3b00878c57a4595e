"""The paper's claims C1-C5, judged from the runs and studies (the report only renders them).

Each claim is a dict ``{"id", "text", "measured", "holds"}``; a failing claim whose cause was
measured also has ``"cause"`` (the factor an ablation names, with its effect sizes). Every
number in ``measured`` and ``cause`` comes from the arguments.
"""

from __future__ import annotations

import math

from analysis.ablation import NO_SINGLE_FACTOR
from analysis.bandwidth_claim import bandwidth_claim, bandwidth_guideline
from analysis.claim_settings import (
    CLAIM_BASIS,
    SETTING_MATCHED,
    SETTING_NOMINAL,
    SETTING_SWEEP_HELD,
    SETTING_WITH_SWEEP,
    montecarlo_verdict,
)
from nonlinear.layout import CHANNELS


def _seconds(value) -> str:
    return "never" if value is None or not math.isfinite(value) else f"{value:.4g} s"


def _claim(cid: str, text: str, measured: str, holds: bool, cause: str | None = None) -> dict:
    out = {"id": cid, "text": text, "measured": measured, "holds": bool(holds)}
    if cause is not None:
        out["cause"] = cause
    return out


def convergence_claim(metrics: dict, T_c: float) -> dict:
    """C1: PT-ADP's worst-channel t_s(0.1 deg) on the paper run is at most T_c.

    Parameters
    ----------
    metrics : dict
        ``{method: method_metrics}`` of the paper runs (:func:`analysis.metrics.method_metrics`);
        its ``"ptadp"`` entry is judged.
    T_c : float
        PT-ADP's prescribed time [s].

    Returns
    -------
    dict
        The claim: ``id`` "C1", ``text``, ``measured`` (the worst and each channel's t_s(0.1 deg)
        [s], "never" for a channel that did not settle) and ``holds``.
    """
    m = metrics["ptadp"]
    ts = [m["channels"][c]["settling_time_s"]["0.1"] for c in CHANNELS]
    worst = math.inf if None in ts else max(ts)
    return _claim(
        "C1",
        f"The proposed method's error converges within T_c = {T_c:g} s (t_s at 0.1 deg, all "
        "channels).",
        f"worst t_s(0.1 deg) = {_seconds(worst)} (roll {_seconds(ts[0])}, pitch {_seconds(ts[1])}, "
        f"yaw {_seconds(ts[2])})",
        worst <= T_c,
    )


def _level(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def ablation_cause(ablation: dict, unit: str) -> str:
    """The ablation's stated cause with every factor's effect of removal, as one sentence.

    Parameters
    ----------
    ablation : dict
        :func:`analysis.ablation.ablation`'s result: ``cause``, ``joint_cause``, ``bound``,
        ``baseline_response``, ``factors`` (each ``name``, ``removal_level``,
        ``removal_response``, ``effect``, ``worsening_levels``) and ``interactions``.
    unit : str
        Unit of the response and of the effects (``"deg"`` for claim C2).

    Returns
    -------
    str
        "cause (removal meets the bound): <cause>" (or "no single factor", with the pair whose
        joint removal meets it), then per factor the response at its best removal or reduction
        [``unit``] and the levels that worsen it, then the 2x2 designs' joint removals and
        interactions.
    """
    base = ablation["baseline_response"]
    if ablation["cause"] != NO_SINGLE_FACTOR:
        head = f"cause (its removal alone meets the bound): {ablation['cause']}"
    elif ablation.get("joint_cause"):
        pair = " and ".join(ablation["joint_cause"])
        head = f"cause: {NO_SINGLE_FACTOR}; removing {pair} together meets the bound"
    else:
        head = (
            f"cause: {NO_SINGLE_FACTOR} meets the bound when removed, nor any pair of the 2x2 "
            "designs"
        )

    def factor_text(f):
        worse = ", ".join(_level(v) for v in f["worsening_levels"])
        return (
            f"{f['name']} -> {_level(f['removal_level'])}: {f['removal_response']:.4g} {unit}"
            + (f", worse at {worse}" if worse else "")
        )

    parts = [factor_text(f) for f in ablation["factors"]]
    pairs = [
        f"{' + '.join(i['factors'])} removed: {i['responses']['both']:.4g} {unit} "
        f"(interaction {i['interaction']:+.2g})"
        for i in ablation.get("interactions", [])
    ]
    return (
        head
        + f"; paper run {base:.4g} {unit}; each factor at its best removal or reduction: "
        + "; ".join(parts)
        + ("; two at a time: " + "; ".join(pairs) if pairs else "")
    )


def accuracy_claim(metrics: dict, bound_deg: float = 0.01, ablation: dict | None = None) -> dict:
    """C2: PT-ADP's max steady |e1| (last 5 s) is within ``bound_deg``.

    The C2 ablation, when given, states the cause of a failure.

    Parameters
    ----------
    metrics : dict
        ``{method: method_metrics}`` of the paper runs; its ``"ptadp"`` entry is judged (the
        largest ``steady_accuracy_deg`` over the channels).
    bound_deg : float
        The claimed accuracy [deg] (the paper's 0.01 deg).
    ablation : dict, optional
        :func:`analysis.ablation.c2_ablation`'s result; read only when the claim fails.

    Returns
    -------
    dict
        The claim: ``id`` "C2", ``text``, ``measured`` (max steady |e1| [deg]) and ``holds``; a
        failed claim with an ablation also has ``cause`` (:func:`ablation_cause`).
    """
    m = metrics["ptadp"]
    acc = max(m["channels"][c]["steady_accuracy_deg"] for c in CHANNELS)
    holds = acc <= bound_deg
    cause = ablation_cause(ablation, "deg") if ablation is not None and not holds else None
    return _claim(
        "C2",
        f"Its accuracy after convergence is within {bound_deg:g} deg (max |e1| over the last 5 s).",
        f"max steady |e1| = {acc:.4g} deg",
        holds,
        cause,
    )


#: the paper's two baselines, ref [9] and ESO-FT, that claim C3 ("smaller than both baselines'")
#: names: the paper's choice, not a capability (every tuning family is compared in the fair
#: comparison, :func:`analysis.comparison.comparison_study`)
BASELINES = ("lpv_ref9", "esoft")


def _moment_ratios(metrics: dict, baselines) -> tuple[list[str], bool]:
    """PT-ADP's peak and energy over the smaller of ``baselines``', per channel.

    And whether all the ratios are < 1.
    """
    m = metrics["ptadp"]
    parts, holds = [], True
    for ch in CHANNELS:
        for key, label in (("peak_moment_Nm", "peak"), ("energy_N2m2s", "energy")):
            best = min(metrics[b]["channels"][ch][key] for b in baselines)
            mine = m["channels"][ch][key]
            holds &= mine < best
            parts.append(f"{ch} {label} {mine / best if best else math.inf:.3g}x")
    return parts, holds


#: the two bars of claim C3's peak: ``(metrics label suffix, shown as)``
PEAK_BARS = (("_bar_t_s", "at equal t_s"), ("_bar_accuracy", "at equal accuracy"))
#: the parts of a located energy (:func:`analysis.band_energy.located_energy`)
_PARTS = (("transient", "low"), ("transient", "high"), ("steady", "low"), ("steady", "high"))


def _peak_bars(metrics: dict) -> tuple[str, dict] | None:
    """PT-ADP's peak over the smaller baseline's at each bar alone, per channel, as text."""
    texts, holds = [], {}
    for suffix, shown in PEAK_BARS:
        members = [f"{b}{suffix}" for b in BASELINES if f"{b}{suffix}" in metrics]
        if not members:
            continue
        ratios = []
        for ch in CHANNELS:
            best = min(metrics[b]["channels"][ch]["peak_moment_Nm"] for b in members)
            mine = metrics["ptadp"]["channels"][ch]["peak_moment_Nm"]
            ratios.append((ch, mine / best if best else math.inf))
        holds[shown] = all(r < 1.0 for _, r in ratios)
        texts.append(
            f"{shown} ({', '.join(members)}): "
            + ", ".join(f"{ch} {r:.3g}x" for ch, r in ratios)
            + (" (holds)" if holds[shown] else " (fails)")
        )
    return ("peak " + "; ".join(texts), holds) if texts else None


def _energy_parts(located: dict, label: str) -> dict:
    """A member's located energy summed over the channels, by part [N^2 m^2 s]."""
    channels = located["members"][label]["channels"]
    return {part: sum(channels[ch][part[0]][part[1]] for ch in CHANNELS) for part in _PARTS}


def _energy_location(located: dict, baselines) -> tuple[str, str] | None:
    """Where PT-ADP's energy differs from each matched baseline's, and the part that decides."""
    members = located.get("members", {})
    if members.get("ptadp") is None:
        return None
    mine = _energy_parts(located, "ptadp")
    split, cut = located["split_s"], located["cut_rad_s"]
    names = {
        ("transient", "low"): f"0-{split:g} s below {cut:g} rad/s",
        ("transient", "high"): f"0-{split:g} s above {cut:g} rad/s",
        ("steady", "low"): f"after {split:g} s below {cut:g} rad/s",
        ("steady", "high"): f"after {split:g} s above {cut:g} rad/s",
    }
    texts, deciding = [], []
    for b in baselines:
        if members.get(b) is None:
            continue
        theirs = _energy_parts(located, b)
        excess = {part: mine[part] - theirs[part] for part in _PARTS}
        total = sum(excess.values())
        decides = max(_PARTS, key=lambda part: excess[part] if total > 0 else -excess[part])
        rest = [part for part in _PARTS if part != decides]
        below = sum(theirs[p] for p in rest)
        rest_ratio = (
            f"{sum(mine[p] for p in rest) / below:.3g}x" if below > 0 else "none in the baseline"
        )
        share = 100.0 * excess[decides] / total if total else 0.0
        texts.append(
            f"{b}: "
            + ", ".join(f"{names[p]} {mine[p]:.4g} vs {theirs[p]:.4g}" for p in _PARTS)
            + f" N^2 m^2 s; PT-ADP {'uses more' if total > 0 else 'saves'} "
            f"{abs(total):.4g} in all, {share:.0f} % of it {names[decides]}; "
            f"the other parts together {rest_ratio}"
        )
        deciding.append(f"{b}: {names[decides]}")
    if not texts:
        return None
    return (
        "energy by window and band (summed over the channels), PT-ADP vs " + "; ".join(texts),
        "; ".join(deciding),
    )


def moment_claim(metrics: dict, energy_located: dict | None = None) -> dict:
    """C3: PT-ADP's peak and energy of the moment are below both baselines', every channel.

    Judged against the baselines' matched members (``<baseline>_matched`` in ``metrics``: the
    least-energy member of each tuning family at least as fast and as accurate as PT-ADP, or the
    closest, :func:`analysis.member_search.match_member`) when they are there; the comparison
    with the baselines at their printed parameters is stated beside it (``printed_measured``,
    ``printed_holds``). Without matched members the claim is judged at the printed parameters.

    Parameters
    ----------
    metrics : dict
        ``{label: method_metrics}``: ``"ptadp"``, and the baselines of :data:`BASELINES` at their
        printed parameters (``"lpv_ref9"``, ``"esoft"``) and/or as matched members
        (``"lpv_ref9_matched"``, ``"esoft_matched"``), each judged with those present.

        The least-energy members at one bar alone (``"<baseline>_bar_t_s"``,
        ``"<baseline>_bar_accuracy"``, :func:`analysis.tuning.single_bar`), when there, judge
        the peak at each bar (``peak_bars``).
    energy_located : dict, optional
        ``{"split_s", "cut_rad_s", "members": {label: located energy or None}}``
        (:func:`analysis.band_energy.located_energy` of ``"ptadp"`` and of the matched
        baselines): the energy by window and band, and the part that decides the energy half.

    Returns
    -------
    dict
        The claim: ``id`` "C3", ``text``, ``measured`` (per channel PT-ADP's peak moment and moment
        energy over the smaller baseline's, as ratios) and ``holds`` (every ratio below 1); judged
        on matched members it also has ``printed_measured`` and ``printed_holds``, with bar
        members ``peak_bars`` (text) and ``peak_holds`` ({bar: bool}), with located energies
        ``energy_located`` (text) and ``decided_by`` (per baseline the window and band holding
        most of PT-ADP's excess, or of its saving); ``mechanism`` states both. Without
        any baseline run: ``measured`` "no
        baseline run" and ``holds`` False.
    """
    text = "Its moments are smaller than both baselines' (peak and energy, every channel)."
    printed = [b for b in BASELINES if b in metrics]
    matched = [f"{b}_matched" for b in BASELINES if f"{b}_matched" in metrics]
    if not printed and not matched:
        return _claim("C3", text, "no baseline run", False)
    p_parts, p_holds = _moment_ratios(metrics, printed) if printed else ([], False)
    p_text = (
        "PT-ADP / smaller printed baseline: " + ", ".join(p_parts)
        if printed
        else "no printed baseline run"
    )
    if not matched:
        return _claim("C3", text, p_text, p_holds)
    m_parts, m_holds = _moment_ratios(metrics, matched)
    out = _claim(
        "C3",
        text,
        f"PT-ADP / smaller matched baseline ({', '.join(matched)}): " + ", ".join(m_parts),
        m_holds,
    )
    out.update(printed_measured=p_text, printed_holds=bool(p_holds))
    bars = _peak_bars(metrics)
    if bars is not None:
        out.update(peak_bars=bars[0], peak_holds=bars[1])
    located = _energy_location(energy_located, matched) if energy_located else None
    if located is not None:
        out.update(energy_located=located[0], decided_by=located[1])
    found = [text for text in ((located or (None,))[0], (bars or (None,))[0]) if text]
    if found:  # shown with the claims, as the other claims' mechanisms are
        head = "energy decided by " + located[1] + "; " if located else ""
        out["mechanism"] = head + "; ".join(found)
    return out


def _gain_mechanism(rows: list, failing: list, T_c: float) -> str:
    """What PT-ADP's logged switching gains at T_c show about the rows that fail with the sweep.

    The comparison is made per channel: the failing rows' lambda_i(T_c) against the holding rows'.
    """
    holding = [r for r in rows if r not in failing]
    gains = {r["offset_deg"]: r.get("ptadp_gains_at_T_c") for r in rows}
    if not failing or not holding or any(g is None for g in gains.values()):
        return ""

    def span(subset):
        values = [v for r in subset for v in gains[r["offset_deg"]]["lambda"]]
        return f"{min(values):.3g}-{max(values):.3g}"

    def gain(r, i):
        return gains[r["offset_deg"]]["lambda"][i]

    below = all(
        max(gain(r, i) for r in failing) < min(gain(r, i) for r in holding)
        for i in range(len(CHANNELS))
    )
    offsets = ", ".join(f"{r['offset_deg']:g}" for r in failing)
    held = ", ".join(_seconds(r["ptadp_frozen_t_s_0.1_s"]) for r in failing)
    finding = (
        "smaller in every channel: the offsets that fail are those whose gains adapted "
        "least from the integral of |S|, and they fail only with the sweep (an interaction "
        "of the initial error with the sweep)"
        if below
        else "not smaller in every channel: the gains at T_c do not separate the failing offsets"
    )
    return (
        f"logged switching gains lambda at T_c = {T_c:g} s: {span(failing)} at the offsets "
        f"that fail with the sweep ({offsets} deg; with the sweep held they settle in {held}), "
        f"{span(holding)} at the others; {finding}" + _sweep_effect_on_gains(rows)
    )


def _sweep_effect_on_gains(rows: list) -> str:
    """How much the sweep changed the switching gains by T_c: the largest relative difference
    between lambda_i(T_c) with the sweep and with it held, over the rows that logged both."""
    pairs = [
        (r["ptadp_gains_at_T_c"]["lambda"], r["ptadp_frozen_gains_at_T_c"]["lambda"])
        for r in rows
        if r.get("ptadp_gains_at_T_c") and r.get("ptadp_frozen_gains_at_T_c")
    ]
    changes = [abs(x - y) / y for swept, held in pairs for x, y in zip(swept, held) if y > 0.0]
    if not changes:
        return ""
    change = max(changes)
    return (
        f"; the sweep changes lambda(T_c) by at most {100 * change:.2g} % (with it against "
        "held), so the gains at T_c are set by the initial error and the sweep acts after "
        "them"
    )


def initial_error_claim(study: dict, T_c: float) -> dict:
    """C4: t_s does not depend on the initial error: below 2 T_c at every offset.

    Judged on PT-ADP with the sweep held at its initial value (so that only the initial error
    differs between rows; ``setting``) over the rows whose angle of attack stayed inside the
    aerodynamic fits; the verdict with the sweep is stated beside it (``with_sweep``), with what
    the logged switching gains at T_c show about the offsets that fail there (``mechanism``), and
    the extrapolated rows and the theorem's setting in the measured text.

    Parameters
    ----------
    study : dict
        :func:`analysis.paper_studies.initial_offset_study`'s result: ``trim`` (its ``message``)
        and ``rows``, per offset ``offset_deg`` [deg], ``extrapolated``, the worst-channel
        ``ptadp_t_s_0.1_s``, ``ptadp_frozen_t_s_0.1_s`` and ``ptadp_theorem_t_s_0.1_s`` [s] and,
        when logged, ``ptadp_gains_at_T_c`` (``lambda`` per channel [rad/s^2]); the first and the
        last row give the range of offsets stated.
    T_c : float
        PT-ADP's prescribed time [s].

    Returns
    -------
    dict
        The claim: ``id`` "C4", ``text``, ``setting``
        (:data:`~analysis.claim_settings.SETTING_SWEEP_HELD`), ``measured`` (the command's trim,
        the worst t_s(0.1 deg) [s] with the sweep held over the rows inside the fits, in the
        theorem's setting, and the extrapolated offsets [deg]), ``holds`` (a row
        inside the fits, and their worst t_s with the sweep held below 2 T_c), ``with_sweep``
        (``setting``, ``measured``: t_s per offset [s]; ``holds``) and ``mechanism`` (text, empty
        when no row fails with the sweep).
    """
    rows = study["rows"]
    inside = [r for r in rows if not r["extrapolated"]]
    lo, hi = rows[0]["offset_deg"], rows[-1]["offset_deg"]

    def worst(key, subset):
        values = [r[key] for r in subset]
        return max(values) if values else math.nan

    judged = worst("ptadp_frozen_t_s_0.1_s", inside)
    outside = [f"{r['offset_deg']:g}" for r in rows if r["extrapolated"]]
    theorem = _seconds(worst("ptadp_theorem_t_s_0.1_s", rows))
    measured = (
        f"command trimmable ({study['trim']['message']}); worst t_s(0.1 deg) with the "
        f"sweep held {_seconds(judged)} over the {len(inside)} of {len(rows)} offsets "
        f"inside the fits; theorem's setting {theorem}; "
        "extrapolated (alpha outside 0-12 deg): "
        + (", ".join(outside) + " deg" if outside else "none")
    )
    failing = [r for r in inside if not r["ptadp_t_s_0.1_s"] < 2 * T_c]
    swept = worst("ptadp_t_s_0.1_s", inside)
    per_offset = ", ".join(
        f"{_seconds(r['ptadp_t_s_0.1_s'])} at {r['offset_deg']:g} deg" for r in inside
    )
    above = ", ".join(f"{r['offset_deg']:g}" for r in failing)
    with_sweep = {
        "setting": SETTING_WITH_SWEEP,
        "measured": f"t_s(0.1 deg) {per_offset}"
        + (f"; above 2 T_c at {above} deg" if failing else ""),
        "holds": bool(inside) and swept < 2 * T_c,
    }
    text = (
        f"Convergence time is independent of the initial error: t_s over initial attitude "
        f"offsets {lo:g}-{hi:g} deg stays below 2 T_c = {2 * T_c:g} s (Theorem 3)."
    )
    out = _claim("C4", text, measured, bool(inside) and judged < 2 * T_c)
    out.update(
        setting=SETTING_SWEEP_HELD,
        with_sweep=with_sweep,
        mechanism=_gain_mechanism(inside, failing, T_c),
    )
    return out


def realistic_accuracy(realistic_metrics: dict | None, bound_deg: float = 0.01) -> dict:
    """C2 in the realistic flight-computer setting: ``{"measured", "holds"}``.

    From PT-ADP's metrics in that setting.

    Parameters
    ----------
    realistic_metrics : dict or None
        PT-ADP's method_metrics with the realistic flight computer; None when that run diverged.
    bound_deg : float
        The claimed accuracy [deg].

    Returns
    -------
    dict
        ``measured`` (max steady |e1| over the channels [deg], or the divergence) and ``holds``
        (that maximum within ``bound_deg``; False for a diverged run).
    """
    if realistic_metrics is None:
        return {
            "measured": "the PT-ADP run with the realistic flight computer diverged",
            "holds": False,
        }
    acc = max(realistic_metrics["channels"][c]["steady_accuracy_deg"] for c in CHANNELS)
    return {"measured": f"max steady |e1| = {acc:.4g} deg", "holds": bool(acc <= bound_deg)}


def _realistic_bandwidth(realistic: dict, judge) -> dict:
    """``{"measured", "holds"}`` of a bandwidth row judged by ``judge`` (realistic computer)."""
    entry = realistic.get("bandwidth")
    if entry is None:
        return {"measured": "not measured: " + realistic.get("bandwidth_note", ""), "holds": None}
    judged = judge(entry)
    return {"measured": judged["measured"], "holds": judged["holds"]}


def claims(
    metrics: dict,
    T_c: float,
    *,
    c4: dict | None = None,
    bandwidth: dict | None = None,
    c2_ablation: dict | None = None,
    sweeps_deg=(),
    ratio_max: float = 0.2,
    variation_max: float = 0.1,
    realistic: dict | None = None,
    montecarlo: dict | None = None,
    montecarlo_setting: str = "Monte Carlo",
    energy_located: dict | None = None,
) -> list[dict]:
    """Claims C1-C5 and the engineering rows from the paper runs' metrics and the studies.

    A missing study leaves its claim out.

    Parameters
    ----------
    metrics : dict
        ``{method: method_metrics}`` of the paper runs.
    T_c : float
        PT-ADP's prescribed time [s].
    c4 : dict, optional
        :func:`analysis.paper_studies.initial_offset_study`.
    bandwidth : dict, optional
        PT-ADP's entry of :func:`analysis.paper_studies.bandwidth_study`.
    c2_ablation : dict, optional
        :func:`analysis.ablation.c2_ablation`.
    sweeps_deg : sequence of float
        Sweeps of the bandwidth study [deg].
    ratio_max : float
        The design guideline's largest ratio of omega_B to the actuator bandwidth [-]
        (:func:`analysis.bandwidth_claim.bandwidth_guideline`, not part of C5).
    variation_max : float
        C5's largest relative variation of that ratio over the sweeps [-]
        (:func:`analysis.bandwidth_claim.bandwidth_claim`).
    realistic : dict, optional
        The realistic flight-computer setting: ``{"metrics": PT-ADP's metrics there or None,
        "bandwidth": PT-ADP's bandwidth entry measured there, or None with ``"bandwidth_note"``
        saying why}``. C2, C5 and E1 then carry ``"realistic": {"measured", "holds"}`` (``holds``
        None for a row not judged there, with the reason as ``measured``).
    montecarlo : dict, optional
        :func:`analysis.montecarlo_tables.montecarlo_claim_fractions`: C1 and C2 then carry
        ``"montecarlo"`` (:func:`analysis.claim_settings.montecarlo_verdict`).
    montecarlo_setting : str
        The Monte Carlo's setting, stated with those verdicts.
    energy_located : dict, optional
        C3's energy by window and band (:func:`moment_claim`).

    Returns
    -------
    list of dict
        The rows in order, each with its ``setting`` and ``basis``
        (:data:`~analysis.claim_settings.CLAIM_BASIS`): C1, C2 (judged at 0.01 deg) and C3
        (:func:`convergence_claim`, :func:`accuracy_claim`, :func:`moment_claim`; without a
        ``"ptadp"`` run each states that it diverged and does not hold), C4 when ``c4`` is given
        (:func:`initial_error_claim`), C5 and the engineering row E1 when ``bandwidth`` is given.
    """
    out = []
    if "ptadp" in metrics:
        out += [
            convergence_claim(metrics, T_c),
            accuracy_claim(metrics, ablation=c2_ablation),
            moment_claim(metrics, energy_located),
        ]
    else:
        out += [
            _claim(cid, "PT-ADP claim", "the PT-ADP run diverged", False)
            for cid in ("C1", "C2", "C3")
        ]
    for claim in out:
        claim.setdefault("setting", SETTING_MATCHED if claim["id"] == "C3" else SETTING_NOMINAL)
    if c4 is not None:
        out.append(initial_error_claim(c4, T_c))
    if bandwidth is not None:
        out += [
            bandwidth_claim(bandwidth, sweeps_deg, variation_max),
            bandwidth_guideline(bandwidth, ratio_max),
        ]
    if realistic is not None:
        judges = {
            "C5": lambda e: bandwidth_claim(e, sweeps_deg, variation_max),
            "E1": lambda e: bandwidth_guideline(e, ratio_max),
        }
        for claim in out:
            if claim["id"] == "C2":
                claim["realistic"] = realistic_accuracy(realistic.get("metrics"))
            elif claim["id"] in judges:
                claim["realistic"] = _realistic_bandwidth(realistic, judges[claim["id"]])
    for claim in out:
        if montecarlo and claim["id"] in montecarlo:
            claim["montecarlo"] = montecarlo_verdict(montecarlo[claim["id"]], montecarlo_setting)
        claim["basis"] = list(CLAIM_BASIS[claim["id"]])
    return out
