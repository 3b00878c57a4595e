"""python-control systems whose signals answer to their aliases as well as to the paper's letters.

The workbench names signals in the paper's letters (gamma roll, phi pitch, psi yaw; body axes ``x``,
``y``, ``z``). A system returned by :func:`lpv.linearize.plant_ss` or
:func:`lpv.analysis.loops.loops` is an :class:`AliasedStateSpace`: indexed by signal names, it also
takes the aliases of :func:`nonlinear.result.signal_aliases`, so ``P["theta", "u_y"]`` and
``P["pitch", "u_pitch"]`` are ``P["phi", "u_y"]``. ``phi`` is never roll. An unknown name raises a
ConfigError that lists the signals and the alias rule. Arithmetic and interconnections return plain
python-control systems.
"""

from __future__ import annotations

import control

from nonlinear.result import alias_table, unknown_signal

__all__ = ["AliasedStateSpace", "aliased"]


class AliasedStateSpace(control.StateSpace):
    """A python-control ``StateSpace`` indexed by signal name or alias (module docstring).

    Parameters
    ----------
    sys : control.StateSpace
        The system, its signals named.
    """

    def __getitem__(self, key):
        """The subsystem ``[outputs, inputs]``; names and aliases resolved to the signal labels."""
        if isinstance(key, tuple) and len(key) == 2:
            key = (_resolved(key[0], self.output_labels), _resolved(key[1], self.input_labels))
        return super().__getitem__(key)


def _resolved(index, labels):
    if isinstance(index, str):
        return _label(index, labels)
    if isinstance(index, list):
        return [_label(i, labels) if isinstance(i, str) else i for i in index]
    return index


def _label(name: str, labels) -> str:
    if name in labels:
        return name
    table = alias_table(labels)
    if name in table:
        return table[name]
    raise unknown_signal(name, labels, table)


def aliased(sys) -> AliasedStateSpace:
    """``sys`` as an :class:`AliasedStateSpace` (the same matrices, names and time base).

    Parameters
    ----------
    sys : control.StateSpace
        A system with named signals.

    Returns
    -------
    AliasedStateSpace
    """
    return AliasedStateSpace(sys)
