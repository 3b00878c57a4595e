"""Packed float64 arrays declared once: named blocks in order, offsets and entry names derived.

A controller's compiled functions read flat arrays (parameters ``pc``, states ``xc``, logged
signals ``sig``). Each array is declared as a :class:`Packing` of blocks::

    SIGNALS = Packing("S_", "NSIG", (
        entries("S", "S", CHANNEL_AXES, "rad/s"),   # S_gamma, S_phi, S_psi at S_S .. S_S + 2
        entry("UPS", "Upsilon", "1"),              # Upsilon at S_UPS
    ))

:func:`render_offsets` writes the offsets of declared arrays as the source of a module of
explicit ``int`` constants (``S_S = 0``, ``S_UPS = 3``, ``NSIG = 4``, each with its owner's
prefix); the package's controllers are declared in :mod:`nonlinear.packed_arrays` and import
their offsets by name from the generated :mod:`nonlinear._offsets`, so compiled code indexes with
compile-time constants exactly as with hand-numbered ones. :attr:`Packing.names` and
:attr:`Packing.units` are the entry names and units (``signal_names``, ``state_names``), and
:meth:`Packing.pack` fills an array from values given by block key.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Block:
    """One named run of entries of a packed array.

    Attributes
    ----------
    key : str
        Constant suffix: the block starts at ``<prefix><key>``.
    names : tuple of str
        One name per entry (the block's size is their number).
    unit : str
        Unit of every entry (``""``: a parameter array, where units live in the description).
    """

    key: str
    names: tuple[str, ...]
    unit: str = ""

    @property
    def size(self) -> int:
        return len(self.names)


def entry(key: str, name: str | None = None, unit: str = "") -> Block:
    """A block of one entry, named ``name`` (default ``key.lower()``).

    Parameters
    ----------
    key : str
        Constant suffix: the entry is at ``<prefix><key>``.
    name : str, optional
        The entry's name.
    unit : str, optional
        Its unit (``""``: a parameter, unit in its description).

    Returns
    -------
    Block
        The block.
    """
    return Block(key, (key.lower() if name is None else name,), unit)


def entries(key: str, label: str, suffixes, unit: str = "", separator: str = "_") -> Block:
    """A block of one entry per suffix, named ``<label><separator><suffix>`` (``S_gamma``).

    Parameters
    ----------
    key : str
        Constant suffix: the block starts at ``<prefix><key>``.
    label : str
        Common start of the names.
    suffixes : iterable of str
        One per entry (``("gamma", "phi", "psi")``).
    unit : str, optional
        Unit of every entry.
    separator : str, optional
        Between label and suffix.

    Returns
    -------
    Block
        The block.
    """
    return Block(key, tuple(f"{label}{separator}{s}" for s in suffixes), unit)


def numbered(key: str, label: str, size: int, unit: str = "") -> Block:
    """A block of ``size`` entries named ``<label>1`` .. ``<label><size>``.

    Parameters
    ----------
    key : str
        Constant suffix: the block starts at ``<prefix><key>``.
    label : str
        Common start of the names.
    size : int
        Number of entries.
    unit : str, optional
        Unit of every entry.

    Returns
    -------
    Block
        The block.
    """
    return Block(key, tuple(f"{label}{j + 1}" for j in range(size)), unit)


class Packing:
    """The declaration of one packed array: blocks in order, each starting where the last ended.

    Parameters
    ----------
    prefix : str
        Prefix of the offset constants (``"C_"``: block ``K`` starts at ``C_K``).
    size_name : str
        Name of the constant holding the array's length (``"NC"``).
    blocks : sequence of Block
    """

    def __init__(self, prefix: str, size_name: str, blocks):
        self.prefix, self.size_name, self.blocks = prefix, size_name, tuple(blocks)
        self.offsets: dict[str, int] = {}
        self.sizes: dict[str, int] = {}
        offset = 0
        for block in self.blocks:
            if block.key in self.offsets:
                raise ValueError(f"block {block.key!r} declared twice")
            self.offsets[block.key], self.sizes[block.key] = offset, block.size
            offset += block.size
        self.size = offset
        self.names = tuple(n for b in self.blocks for n in b.names)
        self.units = tuple(b.unit for b in self.blocks for _ in b.names)

    def constants(self) -> dict[str, int]:
        """``{"<prefix><key>": offset, ..., size_name: size}``."""
        out = {self.prefix + key: offset for key, offset in self.offsets.items()}
        out[self.size_name] = self.size
        return out

    def export(self, namespace: dict) -> None:
        """Define :meth:`constants` in ``namespace`` (a module's ``globals()``)."""
        namespace.update(self.constants())

    def pack(self, **values) -> np.ndarray:
        """The float64 array with each block set from ``values[key]``.

        A block's value is a number or ``size`` numbers. Every block must be given exactly once.
        """
        missing = [key for key in self.offsets if key not in values]
        unknown = [key for key in values if key not in self.offsets]
        if missing or unknown:
            raise ValueError(
                f"{self.size_name}: pack needs every block once: missing {missing}, unknown "
                f"{unknown}"
            )
        out = np.zeros(self.size)
        for key, value in values.items():
            start = self.offsets[key]
            out[start : start + self.sizes[key]] = value
        return out

    def __repr__(self) -> str:
        blocks = ", ".join(f"{self.prefix}{k}={o}" for k, o in self.offsets.items())
        return f"Packing({blocks}, {self.size_name}={self.size})"


def render_offsets(declared, command: str, source: str) -> str:
    """The source of a generated module holding the offsets of ``declared`` as ``int`` constants.

    Parameters
    ----------
    declared : sequence of (str, str, Packing)
        ``(owner, title, packing)``: each constant is named ``<owner>_<constant>`` (``PD_C_KP``),
        or ``<constant>`` for the owner ``""``, and each packing is introduced by a comment with
        its title.
    command : str
        The command that writes the module, named in its header.
    source : str
        The module holding the declarations, named in its header.

    Returns
    -------
    str
        The module's source text.
    """
    lines = [
        '"""Offsets into the packed arrays of compiled code: GENERATED, do not edit.',
        "",
        f"Written by ``{command}``",
        f"from the declarations in :mod:`{source}`; edit those and run the command again.",
        '"""',
    ]
    seen: set[str] = set()
    for owner, title, packing in declared:
        lines += ["", f"# {title}"]
        for name, value in packing.constants().items():
            constant = f"{owner}_{name}" if owner else name
            if constant in seen:
                raise ValueError(f"{constant} declared twice")
            seen.add(constant)
            lines.append(f"{constant} = {value}")
    return "\n".join(lines) + "\n"
