"""Simulation results: named signals with units, metadata, save/load, pandas.

Signal names follow the paper's letters: the attitude is (gamma, phi, psi) = (roll, pitch, yaw)
and body-axis vectors end in ``_x``, ``_y``, ``_z``; so ``e_phi`` is the *pitch* error (not roll,
as phi often means elsewhere). Every signal is also reachable by a roll/pitch/yaw alias, made
by replacing those letters in its name: ``e_pitch`` is ``e_phi``, ``Mg_roll`` is ``Mg_x``,
``xc.xi_yaw`` is ``xc.xi_psi`` (:func:`channel_alias`). The aerospace letter ``theta`` is
accepted for pitch (``e_theta`` is ``e_phi``); ``phi`` is never read as roll, since in the
paper's letters it is pitch (:func:`signal_aliases`).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from safeio.errors import ConfigError
from safeio.files import atomic_open
from safeio.npz import read_npz

#: the largest saved run read [bytes], on disk and once unpacked (an hour of 50 signals at 1 kHz
#: takes 1.4 GB)
MAX_RESULT_BYTES = 4 * 2**30
#: the most arrays a saved run holds: its signals (89-111 for the built-in controllers), the time
#: and the header, with room for a controller that logs many more signals
MAX_SAVED_ARRAYS = 2048


_LETTER = {"gamma": "roll", "phi": "pitch", "psi": "yaw"}
_AXIS = {"x": "roll", "y": "pitch", "z": "yaw"}
#: aerospace letters accepted for the paper's: theta (pitch) for phi. The aerospace phi (roll) is
#: not, since the paper's phi is pitch.
_AEROSPACE = {"phi": "theta"}
#: the alias rule, as the unknown-name errors state it
ALIAS_RULE = (
    "aliases: roll/pitch/yaw for the paper's letters gamma/phi/psi anywhere in a name "
    "and for a last part x/y/z (e_pitch is e_phi, u_roll is u_x), theta for pitch "
    "(e_theta is e_phi); phi is the paper's pitch, never roll"
)


def channel_alias(name: str) -> str:
    """The roll/pitch/yaw name of a signal: ``e_phi`` -> ``e_pitch``, ``u_x`` -> ``u_roll``.

    Whole name parts (between ``_`` and ``.``) that are an attitude letter are replaced anywhere;
    a body axis ``x``, ``y``, ``z`` only as the last part. A name without either is its own alias.

    Parameters
    ----------
    name : str

    Returns
    -------
    str
    """
    parts = re.split(r"([_.])", name)
    out = [_LETTER.get(part, part) for part in parts]
    if len(out) > 1 and out[-1] in _AXIS:
        out[-1] = _AXIS[out[-1]]
    return "".join(out)


def signal_aliases(name: str) -> tuple[str, ...]:
    """Every alias of a signal name: its roll/pitch/yaw alias, then its aerospace-letter alias.

    ``e_phi`` -> ``("e_pitch", "e_theta")``; ``u_x`` -> ``("u_roll",)``; a name without a letter
    or an axis has none. ``theta`` replaces the paper's ``phi`` (pitch); nothing is read as roll
    but ``roll`` itself.

    Parameters
    ----------
    name : str
        A signal name in the paper's letters.

    Returns
    -------
    tuple of str
        Its aliases, each different from ``name``, without repeats.
    """
    parts = re.split(r"([_.])", name)
    aerospace = "".join(_AEROSPACE.get(part, part) for part in parts)
    found = [alias for alias in (channel_alias(name), aerospace) if alias != name]
    return tuple(dict.fromkeys(found))


def alias_table(names) -> dict[str, str]:
    """Alias -> signal name for every alias of ``names`` that is not itself one of ``names``.

    Parameters
    ----------
    names : iterable of str
        Signal names in the paper's letters.

    Returns
    -------
    dict of str to str
    """
    names = list(names)
    taken = set(names)
    return {alias: n for n in names for alias in signal_aliases(n) if alias not in taken}


def unknown_signal(name, names, aliases) -> ConfigError:
    """The error for a signal name that is neither a signal nor an alias: the names, the alias rule
    and the closest name or alias.

    Parameters
    ----------
    name : object
        The name asked for.
    names : iterable of str
        The signal names.
    aliases : iterable of str
        Their aliases.

    Returns
    -------
    ConfigError
        Field ``signal``.
    """
    import difflib

    names = list(names)
    close = difflib.get_close_matches(str(name), names + list(aliases), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return ConfigError(
        "signal",
        f"unknown signal name {name!r}, expected one of {sorted(names)} ({ALIAS_RULE}){hint}",
    )


class SimResult:
    """A simulated run.

    Parameters
    ----------
    t : ndarray
        Logged times [s].
    signals : dict of str to ndarray
        Signal arrays, each the length of ``t``.
    units : dict of str to str
        Unit of every signal.
    meta : dict
        JSON-serialisable metadata: scenario, controller and its options, versions,
        wall time.
    stream : nonlinear.stream.StreamSummary, optional
        The run's metrics streamed by the simulator at every step (whatever was logged);
        not written by :meth:`save`.

    Examples
    --------
    >>> r = SimResult(np.arange(3.0), {"phi": np.zeros(3)}, {"phi": "rad"}, {})
    >>> r["phi"].shape
    (3,)
    """

    def __init__(self, t, signals: dict, units: dict, meta: dict, *, stream=None):
        self.t = np.asarray(t, dtype=float)
        self.signals = {k: np.asarray(v) for k, v in signals.items()}
        missing = set(self.signals) - set(units)
        if missing:
            raise ValueError(f"signals without units: {sorted(missing)}")
        for k, v in self.signals.items():
            if v.shape[0] != self.t.shape[0]:
                raise ValueError(f"signal {k!r} has {v.shape[0]} samples, t has {self.t.shape[0]}")
        self.units = dict(units)
        self.meta = dict(meta)
        self.stream = stream

    def __getitem__(self, name: str) -> np.ndarray:
        """The signal ``name``, or the one whose roll/pitch/yaw alias it is (module docstring)."""
        if name in self.signals:
            return self.signals[name]
        aliases = self.aliases
        original = aliases.get(name)
        if original is not None:
            return self.signals[original]
        raise unknown_signal(name, self.signals, aliases) from None

    def __contains__(self, name: str) -> bool:
        return name in self.signals or name in self.aliases

    @property
    def aliases(self) -> dict[str, str]:
        """Alias -> signal name: the roll/pitch/yaw and ``theta`` aliases.

        As given by :func:`signal_aliases`.
        """
        return alias_table(self.signals)

    @property
    def names(self) -> list[str]:
        """Signal names, in logging order."""
        return list(self.signals)

    def vector(self, *names: str) -> np.ndarray:
        """Signals stacked as columns, shape (len(t), len(names))."""
        return np.column_stack([self[n] for n in names])

    def to_pandas(self):
        """A DataFrame indexed by time [s], one column per signal."""
        import pandas as pd

        frame = pd.DataFrame(self.signals, index=pd.Index(self.t, name="t"))
        frame.attrs["units"] = self.units
        frame.attrs["meta"] = self.meta
        return frame

    def save(self, path) -> Path:
        """Write a compressed ``.npz`` (atomically: temporary file, then rename)."""
        path = Path(path)
        header = json.dumps({"units": self.units, "meta": self.meta, "names": self.names})
        try:
            with atomic_open(path) as fh:
                np.savez_compressed(
                    fh,
                    __t__=self.t,
                    __header__=np.array(header),
                    **{f"s_{i}": self.signals[n] for i, n in enumerate(self.names)},
                )
        except OSError as exc:
            raise OSError(exc.errno, f"cannot write {path}: {exc.strerror}") from None
        return path

    @classmethod
    def load(cls, path) -> SimResult:
        """Read a result written by :meth:`save`.

        Parameters
        ----------
        path : str or path-like
            The ``.npz`` file: a regular file of at most :data:`MAX_RESULT_BYTES`, checked on
            its declared array sizes before any is unpacked (:func:`safeio.npz.read_npz`).

        Returns
        -------
        SimResult
            The saved run.

        Raises
        ------
        ConfigError
            On ``path``: not a regular file, not a saved run, too large, truncated or damaged.
        """
        data = read_npz(
            path,
            "path",
            max_file_bytes=MAX_RESULT_BYTES,
            max_array_bytes=MAX_RESULT_BYTES,
            max_members=MAX_SAVED_ARRAYS,
        )
        try:
            header = json.loads(str(data["__header__"]))
            signals = {n: data[f"s_{i}"] for i, n in enumerate(header["names"])}
            return cls(data["__t__"], signals, header["units"], header["meta"])
        except (KeyError, TypeError, ValueError, AttributeError):
            raise ConfigError(
                "path",
                "is not a run saved by the workbench (its header or arrays are missing or damaged)",
                str(path),
            ) from None

    def __repr__(self) -> str:
        if self.t.size == 0:
            return "SimResult(no log)"
        return (
            f"SimResult({len(self.t)} samples, t = {self.t[0]:.3g}..{self.t[-1]:.3g} s, "
            f"{len(self.signals)} signals)"
        )
