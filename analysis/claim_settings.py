"""Where each claim is judged: its setting, what its verdict rests on, and the rule that
withholds a verdict its studies cannot give.

Every row of :func:`analysis.claims.claims` states the setting it is judged in (``setting``)
and the studies its verdict rests on (``basis``, :data:`CLAIM_BASIS`); its verdicts in the
other settings rest on theirs (:data:`BESIDE_BASIS`, :data:`PRINTED_BASIS`). :func:`withhold`
turns a verdict whose study ran shortened (``--quick``) into "not judged", never into the
shortened study's verdict. :func:`montecarlo_verdict` states a claim over the Monte Carlo runs.
"""

from __future__ import annotations

#: the settings claims are judged in (each claim's ``setting``)
SETTING_NOMINAL = "paper scenario, ideal flight computer (the nominal run)"
SETTING_SWEEP_HELD = "paper scenario, ideal flight computer, sweep held at its initial value"
SETTING_WITH_SWEEP = "paper scenario, ideal flight computer, with the sweep manoeuvre"
SETTING_MATCHED = "paper scenario, ideal flight computer, against the baselines' matched members"


#: what each row's verdict rests on (``basis``): the studies whose grids or searches decide it
CLAIM_BASIS = {
    "C1": ("paper_runs",),
    "C2": ("paper_runs", "c2_ablation"),
    "C3": ("paper_runs", "matched_members"),
    "C4": ("initial_offsets",),
    "C5": ("bandwidth",),
    "E1": ("bandwidth",),
}
#: and what each of its verdicts in another setting rests on (``realistic``: per row)
BESIDE_BASIS = {
    "with_sweep": ("initial_offsets",),
    "montecarlo": ("montecarlo",),
    "realistic": {"C2": ("realistic_runs",), "C5": ("bandwidth",), "E1": ("bandwidth",)},
}
#: C3's comparison with the baselines at their printed parameters rests on the paper runs alone
PRINTED_BASIS = ("paper_runs",)


def _beside_basis(key: str, cid: str) -> tuple:
    basis = BESIDE_BASIS[key]
    return basis.get(cid, ()) if isinstance(basis, dict) else basis


def withhold(rows: list[dict], shortened, reason: str) -> list[dict]:
    """The rows with every verdict that rests on a shortened study withheld: ``holds`` None.

    The rule: a verdict is judged only when none of the studies it rests on (:data:`CLAIM_BASIS`,
    :data:`BESIDE_BASIS`, :data:`PRINTED_BASIS`) ran on a shortened grid or search; otherwise it
    is "not judged (``reason``)", never the verdict of the shortened study, which may be the
    opposite of the full one. The measured figure is kept.

    Parameters
    ----------
    rows : list of dict
        :func:`claims`' result (changed in place and returned).
    shortened : iterable of str
        The studies that ran shortened (names as in :data:`CLAIM_BASIS`, e.g. ``"bandwidth"``).
    reason : str
        Why (``"quick"``), stored as ``not_judged``.

    Returns
    -------
    list of dict
        ``rows``, each withheld row or setting with ``holds`` None and ``not_judged`` = ``reason``
        (``printed_holds`` None and ``printed_not_judged`` for C3's printed comparison).
    """
    shortened = set(shortened)
    for row in rows:
        if shortened & set(row.get("basis", ())):
            row.update(holds=None, not_judged=reason)
        if "printed_holds" in row and shortened & set(PRINTED_BASIS):
            row.update(printed_holds=None, printed_not_judged=reason)
        for key in BESIDE_BASIS:
            entry = row.get(key)
            if entry is not None and shortened & set(_beside_basis(key, row["id"])):
                entry.update(holds=None, not_judged=reason)
    return rows


def montecarlo_verdict(entry: dict, setting: str) -> dict:
    """A claim judged over the Monte Carlo runs: ``{"setting", "measured", "holds", ...entry}``.

    Parameters
    ----------
    entry : dict
        :func:`analysis.montecarlo_tables.montecarlo_claim_fractions`' entry of the claim:
        ``runs``, ``met``, ``diverged`` and ``fraction`` (an Interval dict: ``estimate``, ``low``,
        ``high``, ``confidence``).
    setting : str
        The Monte Carlo's setting, stated with the verdict.

    Returns
    -------
    dict
        The entry with ``setting``, ``measured`` (runs that meet the claim, the fraction and its
        bootstrap interval, the diverged runs) and ``holds`` (every run meets it).
    """
    f = entry["fraction"]
    measured = (
        f"{entry['met']} of {entry['runs']} runs meet it: fraction {f['estimate']:.2f} "
        f"({100 * f['confidence']:g} % bootstrap interval {f['low']:.2f}-{f['high']:.2f})"
        + (f"; {entry['diverged']} diverged" if entry["diverged"] else "")
    )
    return {
        **entry,
        "setting": setting,
        "measured": measured,
        "holds": entry["met"] == entry["runs"],
    }
