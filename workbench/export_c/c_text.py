"""C text generated from the packed-array declarations: offsets, value tables, literals.

Every offset a C law reads is written from the same :class:`~nonlinear.packing.Packing` that the
compiled Python code's offsets (:mod:`nonlinear._offsets`) are generated from, or from the flat
layout of the parameter record the compiled code reads (:mod:`nonlinear.compiled_params`), and
every value from what the simulator passes to the compiled code (``controller.pack()``,
``controller.nominal.pack()``), so the exported code cannot index or read anything else.
"""

from __future__ import annotations

import math

import numpy as np

from nonlinear.packed_arrays import MEASUREMENT, MODEL
from nonlinear.packing import Packing
from safeio.errors import ConfigError

#: units of the vehicle model's blocks (their declaration carries them in comments)
MODEL_UNITS = {
    "JF": "kg m^2",
    "M0": "kg",
    "M1": "kg",
    "XP": "m",
    "YP": "m",
    "LW": "m",
    "IROD": "kg m^2",
    "S0X": "m",
    "S0Z": "m",
    "GRAV": "m/s^2",
    "SWEEP_REF": "rad",
    "SWEEP_UNIT": "rad",
    "VEL": "m/s",
    "QBAR": "Pa",
    "SREF": "m^2",
    "CREF": "m",
    "BREF": "m",
    "HEAD": "1",
    "CLB": "1 per deg^j",
    "CLP": "1 per deg^j",
    "CLR": "1 per deg^j",
    "CM0": "1 per deg^j",
    "CMQ": "1 per deg^j",
    "CNB": "1 per deg^j",
    "CNP": "1 per deg^j",
    "CNR": "1 per deg^j",
    "KM_SLOPE": "1",
    "DCM0_SLOPE": "1",
    "G0": "N m/rad",
    "GEFF_SLOPE": "1",
    "D2MAX": "rad",
    "D2RATE": "rad/s",
    "W2": "rad/s",
    "Z2": "1",
    "W1": "rad/s",
    "Z1": "1",
    "DAMP": "N m",
    "DFREQ": "rad/s",
    "DPHASE": "rad",
    "KUS": "N m s/rad",
    "DUS": "1",
    "ON_AERO": "1 on, 0 off",
    "ON_GRAV": "1 on, 0 off",
    "ON_DIST": "1 on, 0 off",
    "ON_ACT": "1 on, 0 off",
    "ALPHA_MIN": "rad",
    "ALPHA_MAX": "rad",
    "PHI_MAX": "rad",
}


def c_double(value: float, single: bool = False) -> str:
    """The C literal of a finite float64 (shortest text that reads back the same), or INFINITY.

    Parameters
    ----------
    value : float
        The value; +-inf is written as ``INFINITY`` (``<math.h>``).
    single : bool, optional
        Write a ``float`` literal (suffix ``f``).

    Returns
    -------
    str
        The literal.

    Raises
    ------
    ConfigError
        For NaN (no parameter of a design is NaN).
    """
    value = float(value)
    if math.isnan(value):
        raise ConfigError("export.value", "must not be NaN", value)
    if math.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    text = repr(value)
    if "e" not in text and "." not in text:
        text += ".0"
    return text + ("f" if single else "")


def offset_defines(packing: Packing, prefix: str, size: int | None = None) -> list[str]:
    """``#define`` lines of a packing's block offsets and size, named ``<prefix><constant>``.

    Parameters
    ----------
    packing : nonlinear.packing.Packing
        The declaration.
    prefix : str
        The C name prefix (``"HMV_PD_"``).
    size : int, optional
        The entries in use (default: all); the blocks beyond are left out (PT-ADP's variants'
        extra states).

    Returns
    -------
    list of str
        One line per block, then the size.
    """
    size = packing.size if size is None else size
    lines = []
    for block in (b for b in packing.blocks if packing.offsets[b.key] < size):
        unit = f" [{block.unit}]" if block.unit else ""
        what = (
            "no entries"
            if block.size == 0
            else block.names[0]
            if block.size == 1
            else f"{block.names[0]} .. {block.names[-1]}"
        )
        lines.append(
            f"#define {prefix}{packing.prefix}{block.key} {packing.offsets[block.key]}"
            f"  /* {what}{unit} */"
        )
    lines.append(f"#define {prefix}{packing.size_name} {size}")
    return lines


def value_table(name: str, size_macro: str, values, labels, ctype: str = "double") -> list[str]:
    """A ``static const`` array of ``values``, one entry per line with its label as a comment.

    Parameters
    ----------
    name : str
        The C array's name.
    size_macro : str
        The macro of its length.
    values : array_like
        The float64 values.
    labels : sequence of str
        One comment per entry (name and unit).
    ctype : str, optional
        ``"double"`` or ``"float"``.

    Returns
    -------
    list of str
        The lines of the definition.
    """
    values = np.asarray(values, dtype=float).ravel()
    single = ctype == "float"
    lines = [f"static const {ctype} {name}[{size_macro}] = {{"]
    for i, (value, label) in enumerate(zip(values, labels)):
        lines.append(f"    {c_double(value, single)},  /* [{i}] {label} */")
    lines.append("};")
    return lines


def packing_labels(packing: Packing, units: dict[str, str] | None = None) -> list[str]:
    """The label of every entry of a packing: ``<name> [unit]``.

    Parameters
    ----------
    packing : nonlinear.packing.Packing
        The declaration.
    units : dict of str to str, optional
        Units by block key, for blocks declared without one.

    Returns
    -------
    list of str
        One label per entry.
    """
    labels = []
    for block in packing.blocks:
        unit = block.unit or (units or {}).get(block.key, "")
        for entry in block.names:
            labels.append(f"{entry} [{unit}]" if unit else entry)
    return labels


def layout_lines() -> list[str]:
    """The offsets of the measurement ``y`` and the vehicle model ``p`` (``HMV_Y_*``, ``HMV_P_*``).

    Returns
    -------
    list of str
        ``#define`` lines, guarded so that two exported controllers can share a build.
    """
    return (
        [
            "#ifndef HMV_LAYOUT_DEFINED",
            "#define HMV_LAYOUT_DEFINED",
            "/* the measurement y: measured states, then the guidance commands */",
        ]
        + offset_defines(MEASUREMENT, "HMV_")
        + ["/* the vehicle model p (the controller's nominal model) */"]
        + offset_defines(MODEL, "HMV_")
        + ["#endif"]
    )
