"""Re-check every certificate and gain of an ``lpv design --json`` file with NumPy and SciPy alone.

What it trusts: the file's design plants ``A, B, Bw, C, D`` at every grid point (they are the
model; nothing here can linearise it), the LMI scaling ``T_x, T_u`` the certificate was solved
in (it sets the relative size of the residual, not the sign of any LMI), and the file's
specification ``spec.lmi`` (decay ``lambda``, level ``gamma``, ``epsilon``, pole disk, gain
bound). What it checks, for every region, from these alone:

* the gain: ``synthesis.K`` is a finite matrix, and the same gain is the ``K`` of every grid
  point of the region (the one the schedule flies);
* the certificate: ``X`` is finite and symmetric, and with ``Y = K X`` every LMI of the design
  (``X > 0``, decay, pole disk, bounded real, gain bound; the forms of
  :mod:`lpv.synthesis.lmi_problem`, in the scaled coordinates ``X~ = T_x^-1 X T_x^-1``,
  ``Y~ = T_u^-1 Y T_x^-1``) has a relative residual of at most :data:`RESIDUAL_TOL`; in strict mode,
  the regions named in ``shared_with`` hold the same ``X``;
* the closed loop ``A_cl = A + B K`` at every grid point: its decay rate
  ``-max Re eig(A_cl) >= lambda``, the H-infinity norm of ``d -> z``,
  ``(C + D K)(sI - A_cl)^-1 Bw``, by the Hamiltonian level-set method, ``<= gamma``, every pole
  in ``|s| < r`` when a disk is asked, the scaled gain norm ``||T_u^-1 K T_x||_2`` within the gain
  bound when one is asked, each to :data:`FIGURE_RTOL` relative;
* the file's own figures (per grid point decay and H-infinity norm, effort
  ``sqrt(gamma trace(K X K^T))``, scaled gain norm) equal the recomputed ones to
  :data:`MATCH_RTOL` relative.

A file passes (exit status 0) only if it has at least one region, every region is certified in
the file and every check above holds. A region the file does not certify, or a file that
certifies none ("nothing certified"), fails with status 1, as does a failed check. A file that
cannot be read as a regional design - missing, empty, binary, not JSON, a folder, a named pipe
or device, larger than :data:`MAX_FILE_BYTES`, a missing key, a value that is not a finite
number, matrices of inconsistent shapes, no regions at all, or a rate-bounded (``--method
pdlf``) design, which this tool does not re-check - is refused with one line and status 2.

It imports nothing of the workbench, so it can be copied next to a design file and run on its
own: ``python recheck.py design.json`` (or ``python -m lpv.analysis.recheck design.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import stat
import sys

import numpy as np
import scipy.linalg

__all__ = [
    "FIGURE_RTOL",
    "MATCH_RTOL",
    "MAX_FILE_BYTES",
    "RESIDUAL_TOL",
    "InvalidDesignFile",
    "hinf_norm",
    "main",
    "recheck",
]

#: Largest relative LMI residual a certificate may have.
RESIDUAL_TOL = 1e-6
#: Relative tolerance of the recomputed decay, level, pole radius and gain norm against the spec.
FIGURE_RTOL = 1e-4
#: Relative tolerance of the file's own figures against the recomputed ones.
MATCH_RTOL = 1e-6
#: Largest design file read [bytes].
MAX_FILE_BYTES = 64 * 2**20
#: Largest number of states, inputs, disturbances or performance outputs accepted.
MAX_DIMENSION = 64

TRUSTS = (
    "trusts the file's design plants A, B, Bw, C, D, its LMI scaling and its spec.lmi; "
    "re-checks per region with NumPy/SciPy: the gain K (synthesis.K, the same at every "
    f"grid point), the certificate X with Y = K X (LMI residual <= {RESIDUAL_TOL:g}), and "
    "at every grid point A + B K: decay >= lambda, H-inf(d -> z) <= gamma, the pole disk "
    f"and the gain bound if asked (relative {FIGURE_RTOL:g}), and the file's figures "
    f"(relative {MATCH_RTOL:g})"
)


class InvalidDesignFile(ValueError):
    """The file cannot be read as a regional design (one line: where, and what is wrong)."""


def hinf_norm(A, B, C, rtol: float = 1e-10) -> float:
    """H-infinity norm of ``C (sI - A)^-1 B`` (``inf`` when ``A`` is not Hurwitz).

    Level-set iteration: ``gamma`` is a singular value of ``G(jw)`` exactly when
    ``[[A, B B^T / gamma], [-C^T C / gamma, -A^T]]`` has the eigenvalue ``jw``.

    Parameters
    ----------
    A, B, C : ndarray
        State-space matrices (no feedthrough).
    rtol : float, optional
        Relative tolerance of the level-set iteration.

    Returns
    -------
    float
        The norm, or inf.
    """
    A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
    poles = np.linalg.eigvals(A)
    if np.max(poles.real) >= 0.0:
        return float("inf")
    n = A.shape[0]

    def sigma(w):
        return np.linalg.svd(C @ np.linalg.solve(1j * w * np.eye(n) - A, B), compute_uv=False)[0]

    candidates = np.concatenate([[0.0], np.abs(poles)])
    lower = max(sigma(w) for w in candidates)
    if lower == 0.0:
        return 0.0
    for _ in range(100):
        level = (1.0 + 2.0 * rtol) * lower
        H = np.block([[A, B @ B.T / level], [-C.T @ C / level, -A.T]])
        ev = scipy.linalg.eigvals(H)
        w = np.sort(np.abs(ev[np.abs(ev.real) <= 1e-9 * max(1.0, np.max(np.abs(ev)))].imag))
        if w.size == 0:
            return float(level)
        if w.size > 1:
            mids = np.concatenate([np.sqrt(w[:-1] * w[1:]), 0.5 * (w[:-1] + w[1:])])
        else:
            mids = w
        best = max(sigma(x) for x in mids)
        if best <= lower * (1.0 + rtol):
            return float(level)
        lower = best
    return float((1.0 + 2.0 * rtol) * lower)


# --- reading the file, bounded, and its fields, checked ------------------------------
def _kind_of(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def read_design_file(path) -> dict:
    """The JSON object of a design file: a regular UTF-8 file of at most MAX_FILE_BYTES.

    Parameters
    ----------
    path : str or path-like
        The file.

    Returns
    -------
    dict
        Its top-level object.

    Raises
    ------
    InvalidDesignFile
        Missing, not a regular file (never opened for a blocking read), too large, empty, not
        UTF-8, not JSON, or not an object at the top level.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InvalidDesignFile(f"{path}: does not exist") from None
    except OSError as err:
        raise InvalidDesignFile(f"{path}: cannot be opened ({err.strerror or err})") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_FILE_BYTES:
        os.close(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InvalidDesignFile(
                f"{path}: is {_kind_of(info.st_mode)}; give a design file "
                "(lpv design --json --out FILE)"
            )
        raise InvalidDesignFile(f"{path}: is {info.st_size} bytes, more than {MAX_FILE_BYTES}")
    with os.fdopen(fd, "rb") as handle:
        try:
            data = handle.read(MAX_FILE_BYTES + 1)
        except OSError as err:
            raise InvalidDesignFile(f"{path}: cannot be read ({err.strerror or err})") from None
    if len(data) > MAX_FILE_BYTES:
        raise InvalidDesignFile(f"{path}: grew beyond {MAX_FILE_BYTES} bytes while read")
    if not data.strip():
        raise InvalidDesignFile(f"{path}: is empty")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InvalidDesignFile(
            f"{path}: is not UTF-8 text (byte {err.start}); a binary file?"
        ) from None
    try:
        report = json.loads(text)
    except json.JSONDecodeError as err:
        raise InvalidDesignFile(
            f"{path}: is not JSON (line {err.lineno}, column {err.colno}: {err.msg})"
        ) from None
    except RecursionError:
        raise InvalidDesignFile(f"{path}: is JSON nested too deeply to be a design file") from None
    if not isinstance(report, dict):
        raise InvalidDesignFile(
            f"{path}: holds a JSON {type(report).__name__}, not a design object"
        )
    return report


def _float(value) -> float:
    """``float(value)``; an integer beyond the range of floats is inf (JSON allows any integer)."""
    try:
        return float(value)
    except OverflowError:
        return float("inf")


def _get(obj, key, where: str, kind=None):
    if not isinstance(obj, dict):
        raise InvalidDesignFile(f"{where}: must be an object")
    if key not in obj:
        raise InvalidDesignFile(f"{where}.{key}: missing")
    value = obj[key]
    if kind is not None and not isinstance(value, kind):
        names = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
        raise InvalidDesignFile(f"{where}.{key}: must be a {names.replace('NoneType', 'null')}")
    return value


def _number(
    obj, key, where: str, *, optional: bool = False, positive: bool = False
) -> float | None:
    value = _get(obj, key, where)
    if value is None and optional:
        return None
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not number or not np.isfinite(_float(value)):
        alternative = " or null" if optional else ""
        raise InvalidDesignFile(
            f"{where}.{key}: must be a finite number{alternative}, not {value!r}"
        )
    if positive and not value > 0:
        raise InvalidDesignFile(f"{where}.{key}: must be > 0, not {value!r}")
    return _float(value)


def _figure(obj, key, where: str) -> float | None:
    """A figure of the file compared with its recomputation (inf and null allowed)."""
    value = _get(obj, key, where)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or np.isnan(_float(value)):
        raise InvalidDesignFile(f"{where}.{key}: must be a number or null, not {value!r}")
    return _float(value)


def _matrix(obj, key, where: str, shape=None, *, ndim: int = 2) -> np.ndarray:
    value = _get(obj, key, where)
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InvalidDesignFile(f"{where}.{key}: must be a {ndim}-D array of numbers") from None
    if a.ndim != ndim or a.size == 0 or any(d > MAX_DIMENSION for d in a.shape):
        raise InvalidDesignFile(
            f"{where}.{key}: must be a non-empty {ndim}-D array of numbers, "
            f"at most {MAX_DIMENSION} per side"
        )
    if not np.all(np.isfinite(a)):
        raise InvalidDesignFile(f"{where}.{key}: holds a value that is not a finite number")
    if shape is not None and a.shape != tuple(shape):
        raise InvalidDesignFile(f"{where}.{key}: must have shape {tuple(shape)}, not {a.shape}")
    return a


# --- the checks ------------------------------------------------------------------------
def _rel(M, *terms) -> float:
    """``lmax(M)`` relative to the largest entry of ``M`` and of the terms it is made of."""
    M = 0.5 * (M + M.T)
    size = max(float(np.abs(t).max()) for t in (M, *terms))
    return float(np.max(np.linalg.eigvalsh(M)) / max(size, 1e-300))


def _residual(points, lmi, X, Y, gamma) -> float:
    """Largest relative eigenvalue of the design's LMIs (each ``M <= 0``) at a scaled solution."""
    eps, decay, disk, kappa = lmi["epsilon"], lmi["decay"], lmi["pole_disk"], lmi["gain_bound"]
    worst = [_rel(-X)]
    if kappa is not None:
        floor = kappa**2 * np.min(np.linalg.eigvalsh(X)) * np.eye(Y.shape[0])
        worst.append(_rel(-np.block([[floor, Y], [Y.T, X]]), floor, Y, X))
    for A, B, Bw, C, D in points:
        M = A @ X + B @ Y
        shift = (2.0 * decay + eps) * X
        worst.append(_rel(M + M.T + shift, M, shift))
        if disk is not None:
            r = disk - eps
            worst.append(_rel(np.block([[-r * X, M], [M.T, -r * X]]), r * X, M))
        q, p = Bw.shape[1], C.shape[0]
        N = C @ X + D @ Y
        bounded_real = np.block(
            [
                [M + M.T + eps * X, Bw, N.T],
                [Bw.T, -gamma * np.eye(q), np.zeros((q, p))],
                [N, np.zeros((p, q)), -gamma * np.eye(p)],
            ]
        )
        worst.append(_rel(bounded_real, M, Bw, N, np.array(gamma)))
    return max(worst)


def _relative(a, b) -> float:
    if a is None or b is None:
        return 0.0 if a is None and b is None else float("inf")
    if np.isinf(a) or np.isinf(b):
        return 0.0 if a == b else float("inf")
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def _spec_lmi(report) -> dict:
    spec = _get(report, "spec", "file", dict)
    if spec.get("method") == "pdlf" or "rate_bound_deg_s" in spec:
        raise InvalidDesignFile(
            "file: a rate-bounded design (lpv design --method pdlf); this "
            "tool re-checks the regional designs of lpv design only"
        )
    lmi = _get(spec, "lmi", "spec", dict)
    return {
        "decay": _number(lmi, "decay", "spec.lmi"),
        "epsilon": _number(lmi, "epsilon", "spec.lmi", positive=True),
        "gamma": _number(lmi, "gamma", "spec.lmi", optional=True, positive=True),
        "pole_disk": _number(lmi, "pole_disk", "spec.lmi", optional=True, positive=True),
        "gain_bound": _number(lmi, "gain_bound", "spec.lmi", optional=True, positive=True),
    }


def _region_input(region, where: str):
    """The region's gain, certificate, level, scaling and plants, every one checked for shape."""
    syn = _get(region, "synthesis", where, dict)
    grid = _get(region, "grid_points", where, list)
    if not grid:
        raise InvalidDesignFile(
            f"{where}.grid_points: a certified region needs at least one grid point"
        )
    name = _get(syn, "name", f"{where}.synthesis", str)
    first = f"{where}.grid_points[0]"
    A0 = _matrix(grid[0], "A", first)
    n = A0.shape[0]
    m = _matrix(grid[0], "B", first).shape[1]
    K = _matrix(syn, "K", f"{where}.synthesis", (m, n))
    X = _matrix(syn, "X", f"{where}.synthesis", (n, n))
    gamma = _number(syn, "gamma", f"{where}.synthesis", positive=True)
    tx = _matrix(grid[0], "state_scale", first, (n,), ndim=1)
    tu = _matrix(grid[0], "input_scale", first, (m,), ndim=1)
    if not (np.all(tx > 0) and np.all(tu > 0)):
        raise InvalidDesignFile(f"{first}: the LMI scaling must be > 0")
    plants, gains, figures = [], [], []
    for k, g in enumerate(grid):
        at = f"{where}.grid_points[{k}]"
        A = _matrix(g, "A", at, (n, n))
        B = _matrix(g, "B", at, (n, m))
        Bw = _matrix(g, "Bw", at)
        C = _matrix(g, "C", at)
        if Bw.shape[0] != n or C.shape[1] != n:
            raise InvalidDesignFile(f"{at}: Bw must have {n} rows and C {n} columns")
        D = _matrix(g, "D", at, (C.shape[0], m))
        plants.append((A, B, Bw, C, D))
        gains.append(_matrix(g, "K", at, (m, n)))
        for key, ref in (("state_scale", tx), ("input_scale", tu)):
            if not np.array_equal(_matrix(g, key, at, ref.shape, ndim=1), ref):
                raise InvalidDesignFile(f"{at}.{key}: must be the region's one LMI scaling")
        figures.append((_figure(g, "decay", at), _figure(g, "hinf", at)))
    return syn, name, K, X, gamma, tx, tu, plants, gains, figures


def _check_region(region, where: str, lmi: dict) -> dict:
    syn, name, K, X, gamma, tx, tu, plants, gains, figures = _region_input(region, where)
    problems = []
    if any(not np.array_equal(Kg, K) for Kg in gains):
        problems.append("the K of a grid point is not the region's gain synthesis.K")
    if np.max(np.abs(X - X.T)) > 1e-12 * np.max(np.abs(X)):
        problems.append("its certificate X is not symmetric")
    if lmi["gamma"] is not None and gamma != lmi["gamma"]:
        problems.append(f"its level {gamma:g} is not the spec's {lmi['gamma']:g}")
    scaled = [
        (
            A * tx[None, :] / tx[:, None],
            B * tu[None, :] / tx[:, None],
            Bw / tx[:, None],
            C * tx[None, :],
            D * tu[None, :],
        )
        for A, B, Bw, C, D in plants
    ]
    residual = _residual(scaled, lmi, X / np.outer(tx, tx), (K @ X) / np.outer(tu, tx), gamma)
    if not residual <= RESIDUAL_TOL:
        problems.append(f"LMI residual {residual:.3g} > {RESIDUAL_TOL:g} (X does not certify K)")
    decay, hinf, radius, diff = [], [], 0.0, []
    for (A, B, Bw, C, D), (file_decay, file_hinf) in zip(plants, figures):
        Acl = A + B @ K
        poles = np.linalg.eigvals(Acl)
        decay.append(float(-np.max(poles.real)))
        hinf.append(hinf_norm(Acl, Bw, C + D @ K))
        radius = max(radius, float(np.max(np.abs(poles))))
        diff += [_relative(decay[-1], file_decay), _relative(hinf[-1], file_hinf)]
    if not min(decay) >= lmi["decay"] * (1 - FIGURE_RTOL) - 1e-9:
        problems.append(f"decay {min(decay):.6g} 1/s < lambda {lmi['decay']:g}")
    if not max(hinf) <= gamma * (1 + FIGURE_RTOL):
        problems.append(f"H-inf {max(hinf):.6g} > gamma {gamma:.6g}")
    if lmi["pole_disk"] is not None and not radius <= lmi["pole_disk"] * (1 + FIGURE_RTOL):
        problems.append(f"a pole at |s| = {radius:.6g} outside the disk {lmi['pole_disk']:g} rad/s")
    gain_norm = float(np.linalg.norm(K * tx[None, :] / tu[:, None], 2))
    if lmi["gain_bound"] is not None and not gain_norm <= lmi["gain_bound"] * (1 + FIGURE_RTOL):
        problems.append(f"scaled gain norm {gain_norm:.6g} > the bound {lmi['gain_bound']:g}")
    file_effort = _figure(syn, "effort", f"{where}.synthesis")
    effort = float(np.sqrt(gamma * np.trace(K @ X @ K.T))) if file_effort is not None else None
    diff += [
        _relative(effort, file_effort),
        _relative(gain_norm, _figure(syn, "gain_norm_scaled", f"{where}.synthesis")),
    ]
    if max(diff) > MATCH_RTOL:
        problems.append(
            f"the file's figures differ from the recomputed ones by {max(diff):.2g} relative"
        )
    return {
        "name": name,
        "checked": True,
        "residual": residual,
        "decay": decay,
        "hinf": hinf,
        "pole_radius": radius,
        "effort": effort,
        "gain_norm_scaled": gain_norm,
        "max_relative_difference": max(diff),
        "problems": problems,
        "certified": not problems,
    }


def recheck(report) -> list[dict]:
    """Re-check every region of a design report (a dict, or the path of its JSON file).

    Parameters
    ----------
    report : dict or path-like
        The JSON of ``lpv design --json`` (``--out FILE``), or its path.

    Returns
    -------
    list of dict
        Per region, in order: ``name``, ``checked`` (certified in the file, so re-checked) and
        ``certified`` (re-checked and every check holds); for a re-checked region also
        ``residual``, ``decay`` and ``hinf`` (per grid point, [1/s] and [-]), ``pole_radius``
        [rad/s], ``effort``, ``gain_norm_scaled``, ``max_relative_difference`` from the file's
        own figures and ``problems`` (one phrase per failed check).

    Raises
    ------
    InvalidDesignFile
        When the file cannot be read as a regional design (module docstring), with one line.
    """
    if not isinstance(report, dict):
        report = read_design_file(report)
    lmi = _spec_lmi(report)
    regions = _get(report, "regions", "file", list)
    if not regions:
        raise InvalidDesignFile("file.regions: holds no region; nothing to re-check")
    out, certificates = [], {}
    for j, region in enumerate(regions):
        where = f"regions[{j}]"
        syn = _get(region, "synthesis", where, dict)
        certified = _get(syn, "certified", f"{where}.synthesis", bool)
        if not certified:
            status = _get(syn, "status", f"{where}.synthesis", str)
            out.append(
                {
                    "name": _get(syn, "name", f"{where}.synthesis", str),
                    "checked": False,
                    "certified": False,
                    "problems": [
                        f"not certified in the file (status {status}); nothing to re-check"
                    ],
                }
            )
            continue
        try:
            out.append(_check_region(region, where, lmi))
        except np.linalg.LinAlgError as err:  # a non-finite closed loop, say from a huge gain
            name = _get(syn, "name", f"{where}.synthesis", str)
            out.append(
                {
                    "name": name,
                    "checked": True,
                    "certified": False,
                    "problems": [f"its closed loop cannot be computed ({err})"],
                }
            )
        shared = _get(syn, "shared_with", f"{where}.synthesis", list)
        certificates[out[-1]["name"]] = (_matrix(syn, "X", f"{where}.synthesis"), shared)
    for r in out:  # strict mode: one certificate X for every region solved jointly
        X, shared = certificates.get(r["name"], (None, []))
        if any(
            other in certificates and not np.array_equal(certificates[other][0], X)
            for other in shared
            if other != r["name"]
        ):
            r["problems"].append("its certificate X is not the one it is said to share")
            r["certified"] = False
    return out


def _line(r: dict) -> str:
    if "residual" not in r:
        return f"{r['name']}: FAILS: {'; '.join(r['problems'])}"
    figures = (
        f"residual {r['residual']:.3g}, decay >= {min(r['decay']):.6g} 1/s, H-inf <= "
        f"{max(r['hinf']):.6g}, poles |s| <= {r['pole_radius']:.4g} rad/s, largest relative "
        f"difference from the file {r['max_relative_difference']:.2g}"
    )
    if r["certified"]:
        return f"{r['name']}: re-checked: {figures}"
    return f"{r['name']}: FAILS: {'; '.join(r['problems'])} ({figures})"


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``error: ...``, exit status 2)."""

    def error(self, message):
        print(f"error: {message} (usage: {self.prog} DESIGN.json)", file=sys.stderr)
        raise SystemExit(2)


def main(argv=None) -> int:
    """Re-check a design file and print what was checked; the exit status says the verdict.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0: every region certified and re-checked; 1: a check failed or nothing is certified;
        2: the file or the arguments cannot be used (one line on stderr).
    """
    parser = _Parser(
        prog="python -m lpv.analysis.recheck",
        description="Re-check every certificate and gain of an lpv design --json file with NumPy "
        "and SciPy alone. Exit 0: every region certified and re-checked; 1: a check "
        "failed or nothing is certified; 2: the file cannot be read as a regional "
        "design.",
    )
    parser.add_argument("file", metavar="DESIGN.json", help="the file of lpv design --json --out")
    try:
        args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as stop:  # --help (0), or the one line of _Parser.error (2)
        return int(stop.code or 0)
    try:
        with np.errstate(all="ignore"):
            results = recheck(args.file)
    except InvalidDesignFile as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"lpv.analysis.recheck {args.file}: {TRUSTS}")
    for r in results:
        print(_line(r))
    checked = sum(r["checked"] for r in results)
    good = sum(r["certified"] for r in results)
    if checked == 0:
        print(
            f"FAILS: nothing certified: none of the {len(results)} regions is certified in the file"
        )
        return 1
    if good < len(results):
        print(f"FAILS: {good} of {len(results)} regions certified and re-checked")
        return 1
    print(f"re-checked: all {len(results)} regions")
    return 0


if __name__ == "__main__":
    sys.exit(main())
