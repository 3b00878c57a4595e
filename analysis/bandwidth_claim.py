"""Claim C5 and the bandwidth design guideline, from PT-ADP's measured bandwidth across the sweep.

C5 is the paper's claim as it states it: the ratio of the controller's closed-loop bandwidth to
the actuator bandwidth is *maintained* through the morphing, judged as its variation over the
sweeps (range over mean) below a stated fraction. The paper gives no bound on the ratio itself;
the rule of thumb that a loop's bandwidth stay below a fifth of its actuators' is a design
guideline, checked as a separate engineering row (:func:`bandwidth_guideline`), never as part of
the claim. Both count the fitted windows in which a surface limit was active: there the loop is
not small-signal, and the figure is that of the limited loop.
"""

from __future__ import annotations

from nonlinear.layout import CHANNELS

#: the setting C5 and the guideline are judged in (their ``setting``)
SETTING_BANDWIDTH = (
    "paper vehicle at frozen sweeps, ideal flight computer, small sinusoidal "
    "moments injected at the plant input"
)
#: where the guideline's bound comes from (its row names it)
GUIDELINE_SOURCE = (
    "design guideline (rule of thumb: a loop's bandwidth at most 1/5 of its "
    "actuators', so that the actuator lag costs little phase), not a claim of the "
    "paper; the report's bandwidth_ratio_max"
)


def bandwidth_ratios(points: list, amplitude_index: int, key: str = "omega_B_rad_s") -> dict:
    """``{channel: [omega / actuator bandwidth or None per sweep]}`` of one amplitude.

    Parameters
    ----------
    points : list of dict
        :func:`analysis.bandwidth.measure_bandwidth` per sweep.
    amplitude_index : int
        Index of the amplitude in each point's ``amplitudes``.
    key : {"omega_B_rad_s", "omega_BT_rad_s"}
        The crossing: of the input sensitivity S or of the complementary sensitivity T.

    Returns
    -------
    dict
        Per channel ("roll", "pitch", "yaw") a list with one entry per point: the crossing [rad/s]
        over the point's actuator bandwidth [rad/s] [-], None where the point diverged or the
        crossing was not measured.
    """
    out = {}
    for ch in CHANNELS:
        values = []
        for p in points:
            if p["status"] != "ok":
                values.append(None)
                continue
            w = p["amplitudes"][amplitude_index]["channels"][ch][key]
            values.append(None if w is None else w / p["actuator_bandwidth_rad_s"])
        out[ch] = values
    return out


def saturated_windows(points: list, amplitude_index: int) -> tuple[int, int]:
    """Fitted windows of one amplitude in which a surface hit its position or rate limit.

    Parameters
    ----------
    points : list of dict
        :func:`analysis.bandwidth.measure_bandwidth` per sweep (diverged ones are skipped).
    amplitude_index : int
        Index of the amplitude.

    Returns
    -------
    limited, windows : int
        Windows with a limit active, and all windows, over every sweep, channel and frequency.
    """
    flags = [
        flag
        for p in points
        if p["status"] == "ok"
        for c in p["amplitudes"][amplitude_index]["channels"].values()
        for flag in c["saturated"]
    ]
    return sum(flags), len(flags)


def _judged(entry: dict, channel_verdict) -> tuple[bool, list[str]]:
    """Apply ``channel_verdict(values, bt) -> (holds, text)`` to every amplitude and channel.

    A channel with an unmeasured sweep fails; each amplitude's text counts its limited windows.
    """
    points = entry["points"]
    first = points[0]
    amplitudes = [b["amplitude_Nm"] for b in first["amplitudes"]] if first["status"] == "ok" else []
    if not amplitudes:
        return False, [f"the measurement diverged: {points[0].get('message', '')}"]
    holds, parts = True, []
    for a_index, amplitude in enumerate(amplitudes):
        ratios = bandwidth_ratios(points, a_index)
        bt = bandwidth_ratios(points, a_index, "omega_BT_rad_s")
        texts = []
        for ch in CHANNELS:
            values = ratios[ch]
            if any(v is None for v in values):
                holds = False
                missing = sum(v is None for v in values)
                texts.append(f"{ch} not measurable at {missing} of {len(values)} sweeps")
                continue
            ok, text = channel_verdict(values, [v for v in bt[ch] if v is not None])
            holds &= ok
            texts.append(f"{ch} {text}")
        limited, windows = saturated_windows(points, a_index)
        note = f" (a surface limit active in {limited} of {windows} windows)" if limited else ""
        parts.append(f"{amplitude:g} N m: " + ", ".join(texts) + note)
    return holds, parts


def bandwidth_claim(entry: dict, sweeps_deg, variation_max: float) -> dict:
    """C5: the ratio of omega_B to the actuator bandwidth is maintained through the sweep.

    Holds when at every amplitude and channel omega_B was measured at every sweep and its ratio
    to the actuator bandwidth varies by less than ``variation_max`` (range over mean).

    Parameters
    ----------
    entry : dict
        PT-ADP's entry of :func:`analysis.paper_studies.bandwidth_study` (``points`` per sweep).
    sweeps_deg : sequence of float
        The sweeps measured [deg].
    variation_max : float
        Largest relative variation of the ratio over the sweeps [-].

    Returns
    -------
    dict
        The claim: ``id`` "C5", ``text``, ``setting``, ``measured`` (per amplitude [N m] and
        channel the range of the omega_B ratio over the sweeps, its variation [%], the omega_BT
        ratios and the windows with a surface limit active) and ``holds``.
    """

    def verdict(values, bts):
        lo, hi = min(values), max(values)
        variation = (hi - lo) / (0.5 * (hi + lo))
        bt_text = f", omega_BT {min(bts):.3g}-{max(bts):.3g}" if bts else ""
        return variation < variation_max, f"{lo:.3g}-{hi:.3g} ({100 * variation:.0f} %){bt_text}"

    holds, parts = _judged(entry, verdict)
    text = (
        f"The ratio of the proposed controller's closed-loop bandwidth to the actuator "
        f"bandwidth is maintained through the sweep ({min(sweeps_deg):g}-{max(sweeps_deg):g} "
        f"deg): it varies by less than {100 * variation_max:g} %."
    )
    measured = (
        "omega_B / actuator bandwidth (measured, input sensitivity) per injected "
        "amplitude: " + "; ".join(parts)
    )
    return {
        "id": "C5",
        "text": text,
        "setting": SETTING_BANDWIDTH,
        "measured": measured,
        "holds": bool(holds),
    }


def bandwidth_guideline(entry: dict, ratio_max: float) -> dict:
    """The engineering row beside C5: omega_B below ``ratio_max`` of the actuator bandwidth.

    Parameters
    ----------
    entry : dict
        PT-ADP's entry of :func:`analysis.paper_studies.bandwidth_study`.
    ratio_max : float
        The guideline's largest ratio of omega_B to the actuator bandwidth [-].

    Returns
    -------
    dict
        ``id`` "E1", ``kind`` "engineering", ``text`` (the check, labelled a design guideline),
        ``source`` (:data:`GUIDELINE_SOURCE`), ``setting``, ``measured`` (per amplitude [N m] and
        channel the largest ratio over the sweeps) and ``holds`` (every ratio measured and below
        ``ratio_max``).
    """

    def verdict(values, _bts):
        return max(values) < ratio_max, f"at most {max(values):.3g}"

    holds, parts = _judged(entry, verdict)
    text = (
        f"Engineering check, not a claim of the paper: the proposed controller's closed-loop "
        f"bandwidth stays below {ratio_max:g} of the actuator bandwidth at every sweep (a "
        "design guideline)."
    )
    measured = (
        "omega_B / actuator bandwidth, largest over the sweeps, per injected amplitude: "
        + "; ".join(parts)
    )
    return {
        "id": "E1",
        "kind": "engineering",
        "source": GUIDELINE_SOURCE,
        "setting": SETTING_BANDWIDTH,
        "text": text,
        "measured": measured,
        "holds": bool(holds),
    }
