"""Probability laws of uncertain study parameters, and parameter grids.

A law is written as a short text spec (command line, TOML) and parsed into a
frozen object with one job: draw a float from a :class:`numpy.random.Generator`
(at most one uniform number per draw; :mod:`analysis.study` gives every
parameter of every run its own generator) and state its support, which the
study checks against the parameter's valid range before any run.

Specs
-----
``V`` or ``fixed:V``
    Always ``V``.
``uniform:LO:HI``
    Uniform on ``[LO, HI]`` (``LO <= HI``).
``normal:MEAN:STD`` or ``normal:MEAN:STD:LO:HI``
    Gaussian (``STD >= 0``), optionally truncated to ``[LO, HI]`` (drawn by
    inverse CDF, so exactly one uniform draw per sample; an interval that lies
    wholly beyond :data:`TAIL_Z` standard deviations of the mean is drawn by the
    inverse CDF in log space, exact far in the tail). An interval whose
    probability is zero in floating point is refused.
``bernoulli:P``
    1.0 with probability ``P`` in [0, 1], else 0.0 (a switch on or off).
``choice:V1,V2,...`` or ``choice:V1,V2,...@P1,P2,...``
    One of the values, equally likely or with probabilities ``P_i`` in
    [0, 1] summing to 1.

A grid (parameter sweep) is ``LO:HI:N`` (``N`` points from ``LO`` to ``HI``
inclusive, as :func:`numpy.linspace`) or a list ``V1,V2,...``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import log_ndtr, ndtr, ndtri, ndtri_exp

from safeio.errors import ConfigError


def _number(field: str, text: str, what: str) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ConfigError(field, f"{what} must be a number", text) from None
    if not math.isfinite(value):
        raise ConfigError(field, f"{what} must be finite", text)
    return value


@dataclass(frozen=True)
class Fixed:
    """A constant (a parameter held at one value).

    Attributes
    ----------
    value : float
        The value.
    """

    value: float

    def sample(self, rng: np.random.Generator) -> float:
        """``value``; consumes no random numbers."""
        return self.value

    @property
    def support(self) -> tuple[float, float]:
        return (self.value, self.value)

    def __str__(self) -> str:
        return f"fixed:{self.value!r}"


@dataclass(frozen=True)
class Uniform:
    """Uniform law on ``[lo, hi]``.

    Attributes
    ----------
    lo, hi : float
        The interval, ``lo <= hi``.
    """

    lo: float
    hi: float

    def sample(self, rng: np.random.Generator) -> float:
        return float(self.lo + (self.hi - self.lo) * rng.random())

    @property
    def support(self) -> tuple[float, float]:
        return (self.lo, self.hi)

    def __str__(self) -> str:
        return f"uniform:{self.lo!r}:{self.hi!r}"


#: an interval wholly beyond this many standard deviations of the mean is drawn in log space: the
#: plain inverse CDF holds there to 1e-10 standard deviations at most (the spacing of the floats
#: near 1 over the density at 5 sigma), and loses all resolution beyond about 8 (above the mean)
#: or 38 (below it), where it drew the bound every time
TAIL_Z = 5.0


def _lower_tail_quantile(alpha: float, beta: float, u: float) -> float:
    """The standard normal truncated to ``[alpha, beta]`` (``beta`` <= 0) at probability ``u``.

    ``p = Phi(alpha) + (Phi(beta) - Phi(alpha)) u`` formed in log space,
    ``log p = log Phi(beta) + log(u + (1 - u) Phi(alpha) / Phi(beta))``, then inverted by
    ``ndtri_exp``: no probability is rounded to 0 or 1 [-].
    """
    share = u + (1.0 - u) * math.exp(float(log_ndtr(alpha) - log_ndtr(beta)))
    if share <= 0.0:  # u = 0 with alpha = -inf
        return alpha
    return float(ndtri_exp(float(log_ndtr(beta)) + math.log(share)))


def _standard_bounds(mean: float, std: float, lo: float, hi: float) -> tuple[float, float]:
    """The truncation interval in standard deviations from the mean, ``(alpha, beta)`` [-]."""
    return (lo - mean) / std, (hi - mean) / std


def log_mass(mean: float, std: float, lo: float, hi: float) -> float:
    """Natural logarithm of the probability of ``[lo, hi]`` under ``N(mean, std^2)``, in log space.

    Parameters
    ----------
    mean, std : float
        The Gaussian (``std`` > 0), in the parameter's unit.
    lo, hi : float
        The interval, ``lo <= hi`` (infinite ends allowed), same unit.

    Returns
    -------
    float
        ``log(Phi(beta) - Phi(alpha))``; ``-inf`` when the probability is zero in floating point.
    """
    alpha, beta = _standard_bounds(mean, std, lo, hi)
    if alpha > 0.0:  # above the mean: the mirrored lower tail, where Phi keeps its precision
        alpha, beta = -beta, -alpha
    upper = float(log_ndtr(beta))
    if upper == -math.inf:
        return -math.inf
    ratio = math.exp(float(log_ndtr(alpha)) - upper)
    return upper + math.log1p(-ratio) if ratio < 1.0 else -math.inf


@dataclass(frozen=True)
class Normal:
    """Gaussian law ``N(mean, std^2)``, optionally truncated to ``[lo, hi]``.

    Attributes
    ----------
    mean : float
        Mean.
    std : float
        Standard deviation (> 0).
    lo, hi : float
        Truncation bounds (default: none).
    """

    mean: float
    std: float
    lo: float = -math.inf
    hi: float = math.inf

    def sample(self, rng: np.random.Generator) -> float:
        """One draw by inverse CDF from one uniform number (log space beyond :data:`TAIL_Z`)."""
        if self.std == 0.0:
            return float(min(max(self.mean, self.lo), self.hi))
        alpha, beta = _standard_bounds(self.mean, self.std, self.lo, self.hi)
        u = rng.random()
        if beta < -TAIL_Z:
            z = _lower_tail_quantile(alpha, beta, u)
        elif alpha > TAIL_Z:
            z = -_lower_tail_quantile(-beta, -alpha, 1.0 - u)
        else:
            a, b = ndtr(alpha), ndtr(beta)
            z = ndtri(a + (b - a) * u)
        return float(min(max(self.mean + self.std * z, self.lo), self.hi))

    @property
    def support(self) -> tuple[float, float]:
        if self.std == 0.0:
            value = min(max(self.mean, self.lo), self.hi)
            return (value, value)
        return (self.lo, self.hi)

    def __str__(self) -> str:
        tail = "" if math.isinf(self.lo) and math.isinf(self.hi) else f":{self.lo!r}:{self.hi!r}"
        return f"normal:{self.mean!r}:{self.std!r}{tail}"


@dataclass(frozen=True)
class Choice:
    """One of finitely many values, with given probabilities.

    Attributes
    ----------
    values : tuple of float
        The possible values.
    probabilities : tuple of float
        Their probabilities (summing to 1).
    """

    values: tuple[float, ...]
    probabilities: tuple[float, ...]

    def sample(self, rng: np.random.Generator) -> float:
        u = rng.random()
        cumulative = np.cumsum(self.probabilities)
        k = int(np.searchsorted(cumulative, u * cumulative[-1], side="right"))
        return self.values[min(k, len(self.values) - 1)]

    @property
    def support(self) -> tuple[float, float]:
        kept = [v for v, p in zip(self.values, self.probabilities) if p > 0.0]
        return (min(kept), max(kept))

    def __str__(self) -> str:
        values = ",".join(repr(v) for v in self.values)
        return f"choice:{values}@" + ",".join(repr(p) for p in self.probabilities)


Distribution = Fixed | Uniform | Normal | Choice


def _probability(field: str, text: str) -> float:
    p = _number(field, text, "a probability")
    if not 0.0 <= p <= 1.0:
        raise ConfigError(field, "a probability must lie in [0, 1]", p)
    return p


def parse_distribution(field: str, spec) -> Distribution:
    """Parse a law spec (module docstring) for parameter ``field``.

    Parameters
    ----------
    field : str
        The parameter's name, used in every error message.
    spec : str or float
        The spec, or a number (a fixed value).

    Returns
    -------
    Fixed, Uniform, Normal or Choice

    Raises
    ------
    ConfigError
        Unknown law, wrong number of arguments, ``lo > hi``, negative standard
        deviation, a truncation interval of zero probability in floating point
        (:func:`log_mass`), or a probability outside [0, 1] (or not summing to 1).

    Examples
    --------
    >>> parse_distribution("mismatch.inertia", "uniform:0.9:1.1")
    Uniform(lo=0.9, hi=1.1)
    """
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return Fixed(_number(field, spec, "a fixed value"))
    if not isinstance(spec, str) or not spec.strip():
        raise ConfigError(field, "must be a distribution spec such as 'uniform:0.9:1.1'", spec)
    kind, _, rest = spec.strip().partition(":")
    args = rest.split(":") if rest else []
    kind = kind.lower()
    if not rest and kind not in LAWS:
        return Fixed(_number(field, kind, "a fixed value"))
    if kind not in LAWS:
        raise ConfigError(
            field, f"unknown distribution {kind!r}; expected one of {sorted(LAWS)}", spec
        )
    arity = {"fixed": (1,), "uniform": (2,), "normal": (2, 4), "bernoulli": (1,), "choice": (1,)}[
        kind
    ]
    if len(args) not in arity:
        raise ConfigError(
            field,
            f"{LAWS[kind]} takes {' or '.join(map(str, arity))} ':'-separated arguments",
            spec,
        )
    if kind == "fixed":
        return Fixed(_number(field, args[0], "the value"))
    if kind == "uniform":
        lo, hi = (_number(field, a, w) for a, w in zip(args, ("LO", "HI")))
        if lo > hi:
            raise ConfigError(field, f"uniform: LO must be <= HI (LO = {lo!r}, HI = {hi!r})", spec)
        return Uniform(lo, hi)
    if kind == "normal":
        mean, std = _number(field, args[0], "MEAN"), _number(field, args[1], "STD")
        if std < 0.0:
            raise ConfigError(field, "normal: STD must be >= 0", spec)
        if len(args) == 2:
            return Normal(mean, std)
        lo, hi = _number(field, args[2], "LO"), _number(field, args[3], "HI")
        if lo > hi:
            raise ConfigError(field, f"normal: LO must be <= HI (LO = {lo!r}, HI = {hi!r})", spec)
        if std > 0.0 and log_mass(mean, std, lo, hi) == -math.inf:
            raise ConfigError(
                field,
                "normal: [LO, HI] must hold a probability > 0 in floating point "
                "(widen it, move it nearer the mean, or use fixed:V)",
                spec,
            )
        return Normal(mean, std, lo, hi)
    if kind == "bernoulli":
        p = _probability(field, args[0])
        return Choice((0.0, 1.0), (1.0 - p, p))
    values_text, at, probs_text = args[0].partition("@")
    values = tuple(_number(field, v, "a choice value") for v in values_text.split(","))
    if at:
        probs = tuple(_probability(field, p) for p in probs_text.split(","))
        if len(probs) != len(values):
            raise ConfigError(
                field, f"choice: {len(values)} values but {len(probs)} probabilities", spec
            )
        if not math.isclose(sum(probs), 1.0, rel_tol=0.0, abs_tol=1e-9):
            raise ConfigError(field, "choice: probabilities must sum to 1", sum(probs))
    else:
        probs = (1.0 / len(values),) * len(values)
    return Choice(values, probs)


#: Law name -> its spec form, for error messages.
LAWS = {
    "fixed": "fixed:V",
    "uniform": "uniform:LO:HI",
    "normal": "normal:MEAN:STD[:LO:HI]",
    "bernoulli": "bernoulli:P",
    "choice": "choice:V1,V2,...[@P1,P2,...]",
}


#: most values of one swept parameter (a study's total size is bounded by
#: analysis.study.definition.MAX_RUNS)
MAX_GRID_POINTS = 10_000


def parse_grid(field: str, spec) -> tuple[float, ...]:
    """Parse a grid spec ``LO:HI:N`` or ``V1,V2,...`` (or a list of numbers).

    Parameters
    ----------
    field : str
        The parameter's name, for the errors.
    spec : str or sequence of float
        ``"LO:HI:N"``, ``"V1,V2,..."`` or the values.

    Returns
    -------
    tuple of float
        The grid values.

    Raises
    ------
    ConfigError
        Non-numbers, ``N`` not an integer in [1, :data:`MAX_GRID_POINTS`], ``LO > HI``, or an
        empty or longer list.

    Examples
    --------
    >>> parse_grid("ptadp.T_c", "0.5:3:6")
    (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
    """
    if isinstance(spec, (list, tuple)):
        values = tuple(_number(field, v, "a grid value") for v in spec)
    elif isinstance(spec, str) and spec.count(":") == 2:
        lo_text, hi_text, n_text = spec.split(":")
        lo, hi = _number(field, lo_text, "LO"), _number(field, hi_text, "HI")
        try:
            n = int(n_text)
        except ValueError:
            raise ConfigError(field, "grid LO:HI:N: N must be an integer >= 1", spec) from None
        if not 1 <= n <= MAX_GRID_POINTS:
            raise ConfigError(
                field, f"grid LO:HI:N: N must be an integer in [1, {MAX_GRID_POINTS}]", spec
            )
        if lo > hi:
            raise ConfigError(
                field, f"grid LO:HI:N: LO must be <= HI (LO = {lo!r}, HI = {hi!r})", spec
            )
        values = tuple(float(v) for v in np.linspace(lo, hi, n))
    elif isinstance(spec, str) and ":" not in spec:
        values = tuple(_number(field, v, "a grid value") for v in spec.split(","))
    else:
        raise ConfigError(field, "must be a grid 'LO:HI:N' or a list 'V1,V2,...'", spec)
    if not values:
        raise ConfigError(field, "a grid needs at least one value", spec)
    if len(values) > MAX_GRID_POINTS:
        raise ConfigError(
            field, f"a grid holds at most {MAX_GRID_POINTS} values", f"{len(values)} values"
        )
    return values
