"""Validated descriptions of the linear designs.

The base :class:`Spec`, :class:`Weights` and :class:`LmiSpec`.

Each field's default, bounds, unit and description are written once, in its
``Field(...)`` declaration (:func:`safeio.description.field_table` reads them
back). Constructing a spec with a bad value raises
:class:`~safeio.errors.ConfigError` on ``<prefix>.<field>`` (``lmi.decay``,
``weights.W_e``), as every boundary of the workbench does.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

from pydantic import Field, field_validator, model_validator

from safeio.description import Spec

__all__ = ["SOLVERS", "LmiSpec", "Spec", "Weights"]

SOLVERS = ("CLARABEL", "SCS")

_Positive = Annotated[float, Field(gt=0.0)]
#: the attitude-error weight [N m/rad]: the tuning families span 1e3-1e5; a larger one only
#: overflows
_ErrorWeight = Annotated[float, Field(gt=0.0, le=1.0e7)]
#: the moment weight [-]
_MomentWeight = Annotated[float, Field(gt=0.0, le=1.0e4)]


def _three(value):
    """A number stands for the same value on all three axes."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (value,) * 3
    return value


class Weights(Spec):
    """Performance weights of ``z = [W_e e1; W_u (u - u_trim)]`` (diagonals, roll pitch yaw).

    With the disturbance d in N m, ``W_e`` makes ``gamma`` a ratio of moments
    (1 rad of attitude error "costs" W_e N m). A single number sets all three axes.
    """

    prefix: ClassVar[str] = "weights"

    W_e: tuple[_ErrorWeight, _ErrorWeight, _ErrorWeight] = Field(
        (2000.0, 2000.0, 2000.0),
        description=(
            "attitude-error weight per axis [N m/rad], in (0, 1e7]: 1e7 N m/rad asks for 1 N m per "
            "0.1 micro-radian, far past what any surface gives"
        ),
    )
    W_u: tuple[_MomentWeight, _MomentWeight, _MomentWeight] = Field(
        (1.0, 1.0, 1.0), description="moment weight per axis [-], in (0, 1e4]"
    )

    @field_validator("W_e", "W_u", mode="before")
    @classmethod
    def _broadcast(cls, value):
        return _three(value)


class LmiSpec(Spec):
    """What a synthesis must certify (:func:`lpv.synthesis.lmi.synthesize`).

    ``state_scale`` and ``input_scale`` are the diagonals of the numerical
    scaling ``x = T_x x~``, ``u = T_u u~`` of the LMIs. None (the default)
    chooses them from the plants (:func:`lpv.synthesis.lmi_scaling.automatic_scaling`)
    and reports them. The objective and the strictness margins are physical,
    so the scaling changes the conditioning, not the designed gain; only
    ``gain_bound`` is stated in the scaled coordinates (it bounds ``||K~||``).
    """

    prefix: ClassVar[str] = "lmi"

    decay: float = Field(
        0.5, ge=0.0, le=1e4, description="decay rate lambda: every pole has Re s < -lambda [1/s]"
    )
    gamma: float | None = Field(
        3.5, gt=0.0, le=1e8, description="H-infinity level from d to z; None minimises it [-]"
    )
    epsilon: float = Field(
        1e-4,
        gt=0.0,
        lt=1.0,
        description="strictness margin: the LMIs hold with every pole shifted right by "
        "epsilon/2 [1/s]",
    )
    pole_disk: float | None = Field(
        None,
        gt=0.0,
        le=1e6,
        description="radius of the disk |s| < r holding every pole; None: off [rad/s]",
    )
    gain_bound: float | None = Field(
        None,
        gt=0.0,
        le=1e12,
        description="bound on the scaled gain norm ||T_u^-1 K T_x||_2; None: off [-]",
    )
    state_scale: tuple[_Positive, ...] | None = Field(
        None,
        description=(
            "diagonal of T_x, one entry per state; None: chosen from the plants [state units]"
        ),
    )
    input_scale: tuple[_Positive, ...] | None = Field(
        None,
        description=(
            "diagonal of T_u, one entry per input; None: chosen from the plants [input units]"
        ),
    )
    solver: Literal["CLARABEL", "SCS"] = Field(
        "CLARABEL", description="conic solver called through cvxpy"
    )

    @field_validator("solver", mode="before")
    @classmethod
    def _upper(cls, value):
        return value.upper() if isinstance(value, str) else value

    @model_validator(mode="after")
    def _consistent(self):
        for name in ("state_scale", "input_scale"):
            if getattr(self, name) is not None and len(getattr(self, name)) == 0:
                raise ValueError(f"{name}: must have one entry per state or input, or be None")
        return self
