"""Winged-cone hypersonic moment-coefficient fits (data file ``data/winged_cone_moments.toml``).

Each coefficient is a polynomial in angle of attack A [deg] and Mach M with
terms ``A^i M^j``. Under the constant-velocity assumption the Mach number is
constant over a run, so :func:`alpha_polynomial` collapses a fit to exact
coefficients of ``A^0 .. A^5`` at that Mach: the compiled plant then evaluates
a quintic in alpha only.
"""

from __future__ import annotations

import tomllib
from functools import lru_cache
from importlib import resources

import numpy as np

COEFFICIENTS = ("Cl_beta", "Cl_p", "Cl_r", "Cm_0", "Cm_q", "Cn_beta", "Cn_p", "Cn_r")
ALPHA_DEGREE = 5
ALPHA_VALID_DEG = (0.0, 12.0)


def _powers(term: str) -> tuple[int, int]:
    term = term.strip()
    if term == "1":
        return 0, 0
    a_pow = m_pow = 0
    for factor in term.split():
        name, _, power = factor.partition("^")
        power = int(power) if power else 1
        if name == "A":
            a_pow = power
        elif name == "M":
            m_pow = power
        else:
            raise ValueError(f"bad term {term!r} in the aerodynamic data file")
    return a_pow, m_pow


@lru_cache(maxsize=1)
def load_fits() -> dict[str, list[tuple[float, int, int]]]:
    """The fits as ``{name: [(coefficient, power_of_A, power_of_M), ...]}``."""
    text = resources.files("nonlinear").joinpath("data/winged_cone_moments.toml").read_text()
    raw = tomllib.loads(text)["coefficients"]
    return {name: [(float(c), *_powers(term)) for c, term in raw[name]] for name in COEFFICIENTS}


def coefficient(name: str, alpha_deg, mach) -> np.ndarray:
    """Evaluate one fit at angle of attack ``alpha_deg`` [deg] and Mach ``mach``.

    Parameters
    ----------
    name : str
        The coefficient, one of :data:`COEFFICIENTS`.
    alpha_deg : float or array_like
        Angle of attack [deg].
    mach : float or array_like
        Mach number [-].

    Returns
    -------
    numpy.ndarray
        The coefficient [-], broadcast over ``alpha_deg`` and ``mach``.
    """
    a = np.asarray(alpha_deg, dtype=float)
    m = np.asarray(mach, dtype=float)
    return sum(c * a**i * m**j for c, i, j in load_fits()[name])


def alpha_polynomial(name: str, mach: float) -> np.ndarray:
    """Coefficients ``[c0..c5]`` with ``C(A) = sum c_k A^k`` (A in deg) at a fixed Mach.

    Parameters
    ----------
    name : str
        The coefficient, one of :data:`COEFFICIENTS`.
    mach : float
        Mach number [-].

    Returns
    -------
    numpy.ndarray
        The polynomial's coefficients, lowest power first.
    """
    poly = np.zeros(ALPHA_DEGREE + 1)
    for c, i, j in load_fits()[name]:
        poly[i] += c * mach**j
    return poly
