"""Gridded linear parameter-varying systems, and basis functions of parameter-dependent matrices.

A :class:`GriddedLPV` is the system::

    x' = A(sigma, sigma_dot) x + B(sigma) d,    z = C(sigma) x + D(sigma) d,
    A(sigma, sigma_dot) = A(sigma) + sigma_dot A_rate(sigma),    |sigma_dot| <= nu,

known on a grid ``sigma_1 < ... < sigma_N`` of one scheduling parameter, with one
state realisation for every grid point (the matrices of different points act on the
same state). ``A_rate`` carries a plant's own dependence on the rate (zero when the
model has none); the analysis evaluates ``A`` at the two vertices ``sigma_dot = +-nu``,
which covers every rate in between because everything is affine in ``sigma_dot``.

A parameter-dependent matrix ``X(sigma) = sum_i f_i(sigma) X_i`` is described, as in
LPVTools' ``basis(value, derivative)``, by the values ``f_i(sigma_k)`` and the
derivatives ``f_i'(sigma_k)`` at the grid points (:class:`Basis`). Between grid points a
gridded system is known only by interpolation: :meth:`GriddedLPV.interpolated` says so
in the notes it adds.

Units: ``sigma`` in the system's ``parameter_unit`` (deg for the vehicle), ``nu`` in that
unit per second, basis derivatives per that unit, ``A_rate`` per (unit/s).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

from safeio.errors import ConfigError
from safeio.npz import NUMBER_KINDS, read_npz

__all__ = [
    "NPZ_KEYS",
    "Basis",
    "GriddedLPV",
    "constant_basis",
    "load_npz",
    "pointwise_basis",
    "polynomial_basis",
]

#: Arrays of a system file (``--system FILE.npz``); ``rate_bound``, ``A_rate`` and ``basis_names``
#: are optional.
NPZ_KEYS = ("grid", "A", "B", "C", "D", "basis", "basis_derivative")
#: The largest system file read: grid points, states, inputs ``d``, outputs ``z``, basis functions
#: (checked on the file's declared shapes before any array is unpacked)
SYSTEM_LIMITS = {
    "grid points": 200,
    "states": 30,
    "inputs": 30,
    "outputs": 30,
    "basis functions": 10,
}
#: The most grid points x states^2 of a system file: the analysis's semidefinite program grows
#: with both (with 3 basis functions, 20 points of 20 states took 61 s and 50 points 195 s on a
#: busy 2-core machine), so 20 000 bounds it to minutes: 200 points of 10 states, 50 of 20
SYSTEM_POINT_STATES_LIMIT = 20_000
#: The largest system file [bytes], and the most its arrays may take once unpacked [bytes]
SYSTEM_FILE_BYTES = 64 * 2**20


def _array(name, value, ndim):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(name, "must be an array of real numbers", type(value).__name__) from None
    if arr.ndim != ndim:
        raise ConfigError(name, f"must have {ndim} dimensions", arr.shape)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(name, "must be finite (no NaN or inf)")
    return arr


@dataclass(frozen=True)
class Basis:
    """Basis functions ``f_i`` of a parameter-dependent matrix, as values and derivatives on a grid.

    Attributes
    ----------
    values : ndarray, shape (N, k)
        ``f_i(sigma_n)``.
    derivatives : ndarray, shape (N, k)
        ``d f_i / d sigma`` at ``sigma_n`` [1 / parameter unit].
    names : tuple of str
        One name per function (for reports).
    functions : callable or None
        ``sigma -> (values (M, k), derivatives (M, k))`` to evaluate off the grid (for a check on
        a finer grid); None for a basis known only at the grid points.
    """

    values: np.ndarray
    derivatives: np.ndarray
    names: tuple[str, ...] = ()
    functions: object = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        v = _array("basis", self.values, 2)
        d = _array("basis_derivative", self.derivatives, 2)
        if v.shape[1] == 0:
            raise ConfigError("basis", "needs at least one function", v.shape)
        if d.shape != v.shape:
            raise ConfigError(
                "basis_derivative", f"must have the shape of basis {v.shape}", d.shape
            )
        names = tuple(self.names) if self.names else tuple(f"f{i}" for i in range(v.shape[1]))
        if len(names) != v.shape[1]:
            raise ConfigError(
                "basis_names", f"must name each of the {v.shape[1]} functions", len(names)
            )
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "derivatives", d)
        object.__setattr__(self, "names", names)

    @property
    def size(self) -> int:
        return self.values.shape[1]

    def at(self, sigma) -> Basis:
        """The same functions evaluated on another grid (needs ``functions``)."""
        if self.functions is None:
            raise ConfigError(
                "basis", "is known only at its grid points; give functions to evaluate it elsewhere"
            )
        v, d = self.functions(np.asarray(sigma, dtype=float))
        return Basis(v, d, self.names, self.functions)


@dataclass(frozen=True)
class _Monomials:
    """``sigma -> (s^k, d s^k / d sigma)`` per power ``k``, ``s = (sigma - center) / half_width``; a
    class rather than a closure so that a basis (and a design holding one) pickles to a worker."""

    powers: tuple[int, ...]
    center: float
    half_width: float

    def __call__(self, x):
        s = (np.asarray(x, dtype=float).reshape(-1) - self.center) / self.half_width
        values = np.stack([s**k for k in self.powers], axis=1)
        derivs = np.stack(
            [k * s ** (k - 1) / self.half_width if k else np.zeros_like(s) for k in self.powers],
            axis=1,
        )
        return values, derivs


def polynomial_basis(
    grid, spec: str = "1,s,s2", *, center: float | None = None, half_width: float | None = None
) -> Basis:
    """Monomials of the normalised parameter ``s = (sigma - center) / half_width``.

    Parameters
    ----------
    grid : array_like
        Grid points [parameter unit].
    spec : str
        Comma-separated terms ``1``, ``s``, ``s2``, ``s3``... (``sK`` is ``s**K``).
    center, half_width : float, optional
        Default: the middle and half the span of the grid. The span of the basis (so the
        bound) does not depend on them, only the conditioning of the LMIs.

    Returns
    -------
    Basis
        The monomials and their derivatives on the grid.
    """
    sigma = _array("grid", grid, 1)
    terms = [t.strip() for t in str(spec).split(",") if t.strip()]
    if not terms:
        raise ConfigError("--basis", "needs at least one term such as 1,s,s2", spec)
    powers = []
    for t in terms:
        m = re.fullmatch(r"1|s(\d*)", t)
        if m is None:
            raise ConfigError("--basis", "terms must be 1, s, s2, s3, ... (powers of s up to 8)", t)
        k = 0 if t == "1" else int(m.group(1) or 1)
        if k > 8 or k in powers:
            raise ConfigError("--basis", "each power of s once, up to s8", t)
        powers.append(k)
    c = 0.5 * (sigma.min() + sigma.max()) if center is None else float(center)
    h = 0.5 * (sigma.max() - sigma.min()) if half_width is None else float(half_width)
    if not (math.isfinite(h) and h > 0):
        h = 1.0
    names = tuple("1" if k == 0 else ("s" if k == 1 else f"s{k}") for k in powers)
    functions = _Monomials(tuple(powers), c, h)
    v, d = functions(sigma)
    return Basis(v, d, names, functions)


def constant_basis(n_points: int) -> Basis:
    """``X(sigma) = X_1``: the parameter-independent certificate (rate-unbounded analysis).

    Parameters
    ----------
    n_points : int
        Number of grid points.

    Returns
    -------
    Basis
        One basis function equal to 1, derivative 0.
    """
    return Basis(
        np.ones((n_points, 1)), np.zeros((n_points, 1)), ("1",), _Monomials((0,), 0.0, 1.0)
    )


def pointwise_basis(n_points: int) -> Basis:
    """One free matrix per grid point (``f_i(sigma_n) = 1`` if ``i = n``), derivatives zero.

    With ``nu = 0`` the analysis then decouples into one bounded-real LMI per point, whose
    optimum is the worst frozen-point H-infinity norm. Known only at the grid points.

    Parameters
    ----------
    n_points : int
        Number of grid points.

    Returns
    -------
    Basis
        ``n_points`` indicator functions.
    """
    return Basis(
        np.eye(n_points), np.zeros((n_points, n_points)), tuple(f"e{i}" for i in range(n_points))
    )


@dataclass(frozen=True)
class GriddedLPV:
    """A linear parameter-varying system on a grid of one parameter.

    Attributes
    ----------
    grid : ndarray, shape (N,)
        Increasing grid points [parameter unit].
    A, B, C, D : ndarray
        Shapes (N, n, n), (N, n, q), (N, p, n), (N, p, q); ``d -> z`` of every frozen point.
    basis : Basis
        Basis functions of the certificate, on ``grid``.
    rate_bound : float
        ``nu >= 0`` [parameter unit / s]: the analysis covers ``|sigma_dot| <= nu``.
    A_rate : ndarray or None
        ``dA / d sigma_dot`` (N, n, n) [per (unit/s)]; None: A does not depend on the rate.
    parameter_unit : str
    notes : tuple of str
        What the model leaves out or approximates (carried into every result).
    label : str
    """

    grid: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    basis: Basis
    rate_bound: float = 0.0
    A_rate: np.ndarray | None = None
    parameter_unit: str = ""
    notes: tuple[str, ...] = ()
    label: str = ""

    def __post_init__(self):
        grid = _array("grid", self.grid, 1)
        N = grid.size
        if N < 1:
            raise ConfigError("grid", "needs at least one point", grid.shape)
        if np.any(np.diff(grid) <= 0):
            raise ConfigError("grid", "must be strictly increasing", grid.tolist())
        A, B, C, D = (_array(k, getattr(self, k), 3) for k in ("A", "B", "C", "D"))
        n, q, p = A.shape[1], B.shape[2], C.shape[1]
        expected = {"A": (N, n, n), "B": (N, n, q), "C": (N, p, n), "D": (N, p, q)}
        for name, arr in zip("ABCD", (A, B, C, D)):
            if arr.shape != expected[name]:
                raise ConfigError(
                    name,
                    f"must have shape {expected[name]} (grid of {N} points, {n} states, "
                    f"{q} inputs, {p} outputs)",
                    arr.shape,
                )
        if n == 0 or q == 0 or p == 0:
            raise ConfigError("A", "needs at least one state, one input and one output", (n, q, p))
        if not isinstance(self.basis, Basis):
            raise ConfigError("basis", "must be a Basis", type(self.basis).__name__)
        if self.basis.values.shape[0] != N:
            raise ConfigError(
                "basis", f"must have one row per grid point ({N})", self.basis.values.shape
            )
        try:
            nu = float(self.rate_bound)
        except (TypeError, ValueError):
            raise ConfigError(
                "rate_bound", "must be a number >= 0 [unit/s]", self.rate_bound
            ) from None
        if not (math.isfinite(nu) and nu >= 0):
            raise ConfigError("rate_bound", "must be finite and >= 0 [unit/s]", self.rate_bound)
        A_rate = None
        if self.A_rate is not None:
            A_rate = _array("A_rate", self.A_rate, 3)
            if A_rate.shape != A.shape:
                raise ConfigError("A_rate", f"must have the shape of A {A.shape}", A_rate.shape)
        for name, value in (
            ("grid", grid),
            ("A", A),
            ("B", B),
            ("C", C),
            ("D", D),
            ("A_rate", A_rate),
            ("rate_bound", nu),
            ("notes", tuple(self.notes)),
        ):
            object.__setattr__(self, name, value)

    @property
    def dims(self) -> tuple[int, int, int, int]:
        """(N grid points, n states, q inputs d, p outputs z)."""
        return self.grid.size, self.A.shape[1], self.B.shape[2], self.C.shape[1]

    @property
    def rate_signs(self) -> tuple[float, ...]:
        """The rate vertices to check: both signs, or one when nothing depends on the rate."""
        moves = self.rate_bound > 0 and (np.any(self.basis.derivatives) or self.A_rate is not None)
        return (1.0, -1.0) if moves else (0.0,)

    def vertex_A(self, k: int, sign: float) -> np.ndarray:
        """``A(sigma_k, sign * nu)``."""
        if self.A_rate is None or sign == 0.0:
            return self.A[k]
        return self.A[k] + sign * self.rate_bound * self.A_rate[k]

    def replace(self, **changes) -> GriddedLPV:
        return replace(self, **changes)

    def with_basis(self, basis: Basis) -> GriddedLPV:
        return replace(self, basis=basis)

    def with_rate_bound(self, nu: float) -> GriddedLPV:
        return replace(self, rate_bound=nu)

    def interpolated(self, grid) -> GriddedLPV:
        """The system on another grid inside this one, every matrix linear between grid points.

        The basis is evaluated by its functions when it has them, else interpolated too; the
        notes say which.
        """
        fine = _array("grid", grid, 1)
        if fine.min() < self.grid[0] - 1e-12 or fine.max() > self.grid[-1] + 1e-12:
            raise ConfigError(
                "grid",
                f"must lie in [{self.grid[0]:g}, {self.grid[-1]:g}]",
                [fine.min(), fine.max()],
            )

        def lin(arr):
            flat = arr.reshape(arr.shape[0], -1)
            cols = [np.interp(fine, self.grid, flat[:, j]) for j in range(flat.shape[1])]
            return np.stack(cols, axis=1).reshape((fine.size,) + arr.shape[1:])

        notes = list(self.notes) + ["matrices between grid points interpolated linearly"]
        if self.basis.functions is not None:
            basis = self.basis.at(fine)
        else:
            basis = Basis(lin(self.basis.values), lin(self.basis.derivatives), self.basis.names)
            notes.append("basis values and derivatives between grid points interpolated linearly")
        return replace(
            self,
            grid=fine,
            A=lin(self.A),
            B=lin(self.B),
            C=lin(self.C),
            D=lin(self.D),
            A_rate=None if self.A_rate is None else lin(self.A_rate),
            basis=basis,
            notes=tuple(notes),
        )

    def summary(self) -> dict:
        _N, n, q, p = self.dims
        return {
            "label": self.label,
            "grid": self.grid.tolist(),
            "parameter_unit": self.parameter_unit,
            "rate_bound": self.rate_bound,
            "states": n,
            "inputs": q,
            "outputs": p,
            "basis": list(self.basis.names),
            "rate_dependent_A": self.A_rate is not None,
            "notes": list(self.notes),
        }

    @classmethod
    def from_statespace(
        cls, systems, grid, basis: Basis, *, rate_bound: float = 0.0, A_rate=None, **kwargs
    ) -> GriddedLPV:
        """From one python-control ``StateSpace`` per grid point (one realisation for all)."""
        mats = []
        for k, sys in enumerate(systems):
            try:
                mats.append(tuple(np.asarray(getattr(sys, m), dtype=float) for m in "ABCD"))
            except AttributeError:
                raise ConfigError(
                    f"systems[{k}]", "must be a StateSpace (with A, B, C, D)", type(sys).__name__
                ) from None
            if getattr(sys, "dt", 0) not in (0, None):
                raise ConfigError(f"systems[{k}]", "must be continuous-time (dt = 0)", sys.dt)
        if not mats:
            raise ConfigError("systems", "needs one StateSpace per grid point", 0)
        shapes = {tuple(m.shape for m in mat) for mat in mats}
        if len(shapes) != 1:
            raise ConfigError(
                "systems",
                "must all have the same numbers of states, inputs and outputs",
                sorted(shapes),
            )
        A, B, C, D = (np.stack([mat[i] for mat in mats]) for i in range(4))
        return cls(grid, A, B, C, D, basis, rate_bound, A_rate, **kwargs)

    def save_npz(self, path) -> None:
        """Write the system in the ``--system`` file layout.

        The keys are :data:`NPZ_KEYS`, plus the optional keys.
        """
        extra = {"rate_bound": self.rate_bound, "basis_names": np.array(self.basis.names)}
        if self.A_rate is not None:
            extra["A_rate"] = self.A_rate
        np.savez(
            path,
            grid=self.grid,
            A=self.A,
            B=self.B,
            C=self.C,
            D=self.D,
            basis=self.basis.values,
            basis_derivative=self.basis.derivatives,
            **extra,
        )


def _system_sizes(headers: dict) -> None:
    """Refuse a system file whose declared shapes pass :data:`SYSTEM_LIMITS` (before unpacking)."""
    missing = [k for k in NPZ_KEYS if k not in headers]
    if missing:
        raise ConfigError("--system", f"needs the arrays {list(NPZ_KEYS)}; missing {missing}")
    ndims = {
        "grid": (1,),
        "A": (3,),
        "B": (3,),
        "C": (3,),
        "D": (3,),
        "A_rate": (3,),
        "rate_bound": (0,),
        "basis": (1, 2),
        "basis_derivative": (1, 2),
        "basis_names": (1,),
    }
    for name, header in headers.items():
        if name in ndims and len(header.shape) not in ndims[name]:
            raise ConfigError(
                f"--system array {name!r}",
                f"must have {' or '.join(map(str, ndims[name]))} dimensions",
                header.shape,
            )
        if name != "basis_names" and header.dtype.kind not in NUMBER_KINDS:
            raise ConfigError(f"--system array {name!r}", "must hold numbers", header.dtype.str)
    shape = {name: h.shape for name, h in headers.items()}
    leading = [s[0] for n, s in shape.items() if n not in ("rate_bound", "basis_names") and s]
    sizes = {
        "grid points": max(leading),
        "states": max(shape["A"][1:] + shape["B"][1:2] + shape["C"][2:]),
        "inputs": max(shape["B"][2], shape["D"][2]),
        "outputs": max(shape["C"][1], shape["D"][1]),
        "basis functions": max(
            shape["basis"][1:]
            + shape["basis_derivative"][1:]
            + (1,)
            + shape.get("basis_names", (0,))
        ),
    }
    for what, size in sizes.items():
        if size > SYSTEM_LIMITS[what]:
            limits = ", ".join(f"{v} {k}" for k, v in SYSTEM_LIMITS.items())
            raise ConfigError(
                "--system",
                f"declares {size} {what}; at most {SYSTEM_LIMITS[what]} "
                f"are analysed (limits: {limits})",
            )
    work = sizes["grid points"] * sizes["states"] ** 2
    if work > SYSTEM_POINT_STATES_LIMIT:
        raise ConfigError(
            "--system",
            f"declares {sizes['grid points']} grid points of "
            f"{sizes['states']} states: grid points x states^2 = {work}, "
            f"at most {SYSTEM_POINT_STATES_LIMIT} are analysed (e.g. 200 "
            "points of 10 states, 50 of 20)",
        )


def load_npz(path, *, rate_bound: float | None = None) -> GriddedLPV:
    """Read a system file: ``grid`` (N), ``A`` (N, n, n), ``B`` (N, n, m), ``C`` (N, p, n),
    ``D`` (N, p, m), ``basis`` (N, k), ``basis_derivative`` (N, k); optional ``A_rate``,
    ``rate_bound`` (overridden by the argument) and ``basis_names``.

    Parameters
    ----------
    path : str or path-like
        The ``.npz`` file: a regular file of at most :data:`SYSTEM_FILE_BYTES`, within
        :data:`SYSTEM_LIMITS` and :data:`SYSTEM_POINT_STATES_LIMIT`.
    rate_bound : float, optional
        Bound nu on the parameter rate [grid unit/s]; overrides the file's.

    Returns
    -------
    GriddedLPV
        The validated gridded system.

    Raises
    ------
    ConfigError
        On ``--system``: not a regular file, not an ``.npz``, truncated or damaged, a missing
        array, declared sizes over the limits (read from the arrays' headers before they are
        unpacked), wrong shapes, NaN or infinite values.
    """
    arrays = read_npz(
        path,
        "--system",
        max_file_bytes=SYSTEM_FILE_BYTES,
        max_array_bytes=SYSTEM_FILE_BYTES,
        check=_system_sizes,
    )
    names = tuple(str(s) for s in arrays.get("basis_names", ()))
    basis_values = _array("basis", arrays["basis"], arrays["basis"].ndim)
    basis_values = basis_values[:, None] if basis_values.ndim == 1 else basis_values
    basis_derivs = _array(
        "basis_derivative", arrays["basis_derivative"], arrays["basis_derivative"].ndim
    )
    basis_derivs = basis_derivs[:, None] if basis_derivs.ndim == 1 else basis_derivs
    nu = rate_bound if rate_bound is not None else float(arrays.get("rate_bound", 0.0))
    return GriddedLPV(
        arrays["grid"],
        arrays["A"],
        arrays["B"],
        arrays["C"],
        arrays["D"],
        Basis(basis_values, basis_derivs, names),
        nu,
        arrays.get("A_rate"),
        label=str(path),
    )
