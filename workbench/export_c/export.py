"""The exported files of one controller: C99 source, its header and its parameter header.

For a built controller (its parameters validated, a scheduled one designed),
:func:`exported_files` gives the text of three files, ``<name>.c``, ``<name>.h`` and
``<name>_params.h``, and :func:`export_controller` writes them into an output folder under the
workbench's folder rule (:class:`safeio.output_folder.OutputFolder`). The C interface, per
controller (``hmv_pd_...``, ``HMV_PD_...``)::

    typedef struct { double xc[...]; } hmv_pd_state;      /* the caller owns it */
    void hmv_pd_init(const double y0[HMV_NY], hmv_pd_state *state);
    void hmv_pd_output(double t, const double y[HMV_NY], const hmv_pd_state *state,
                       double u[3], double sig[HMV_PD_NSIG]);
    void hmv_pd_derivative(double t, const double y[HMV_NY], const hmv_pd_state *state,
                           const double u[3], double dxc[HMV_PD_NXC_STORAGE]);
    void hmv_pd_step(double t, const double y[HMV_NY], double sample_time_s,
                     const hmv_pd_state *state, double u[3], double sig[HMV_PD_NSIG],
                     hmv_pd_state *next);

``y`` is the workbench's measurement vector: the measured states, then the guidance commands
(the reference), at the offsets ``HMV_Y_*``. ``step`` is one sample of the discrete flight
computer: ``u`` held over the sample and ``next = state + T_s dxc`` (the simulator's update
with ``discrete = true``). No memory is allocated and nothing global is written: the
parameters are ``static const`` tables, the state is the caller's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hmv.registry import parameter_table
from nonlinear.compiled_params import flat_values, record_packing
from nonlinear.packed_arrays import (
    ESOFT_SIGNALS,
    ESOFT_STATES,
    LPV_SIGNALS,
    LPV_STATES,
    MODEL,
    PD_SIGNALS,
    PTADP_SIGNALS,
    PTADP_STATES,
)
from nonlinear.packing import Packing
from safeio.errors import ConfigError
from safeio.output_folder import OutputFolder
from workbench.export_c import laws
from workbench.export_c.c_helpers import helper_source
from workbench.export_c.c_text import (
    MODEL_UNITS,
    layout_lines,
    offset_defines,
    packing_labels,
    value_table,
)
from workbench.export_c.single import to_single


@dataclass(frozen=True)
class ExportSpec:
    """What one registered controller exports.

    Attributes
    ----------
    law : workbench.export_c.laws.Law
        Its C law.
    states, signals : Packing or None
        The declarations of ``xc`` and ``sig`` (None: no states).
    tables : callable, optional
        ``tables(controller)``: further constant tables of the parameter header, as
        ``(name, values, labels, what)`` (the table ``<prefix>_<name>``, its size
        ``<PREFIX>_N<NAME>``; the init reads it as ``<name>``).
    """

    law: laws.Law
    states: Packing | None
    signals: Packing
    tables: Callable | None = None


def _dc_table(controller) -> list[tuple]:
    """``dc``: each point system's ``A_j^-1 B_j`` (n_j x 9, row-major), for the init.

    The systems start at ``x_j(0) = -A_j^-1 B_j v(0)``
    (:meth:`lpv.controllers.lti_adapter.LtiSystems.initial_state_at`); the flight computer
    multiplies by the map exported here instead of solving ``A_j x = B_j v(0)``.
    """
    values, labels = [], []
    for j, system in enumerate(controller._systems):
        dc = np.linalg.solve(np.asarray(system.A), np.asarray(system.B))
        values.append(dc.ravel())
        labels += [
            f"(A{j + 1}^-1 B{j + 1})[{r}][{c}] [state unit per input unit]"
            for r in range(dc.shape[0])
            for c in range(dc.shape[1])
        ]
    return [("dc", np.concatenate(values), labels, "the systems' maps A_j^-1 B_j of the init")]


def _flown_dc_table(controller) -> list[tuple]:
    """:func:`_dc_table` of the :class:`~lpv.controllers.lti_adapter.LtiSystems` that a controller
    flies (``lpv_of``: its output-feedback design's point controllers)."""
    return _dc_table(controller.flown)


#: registry name -> its export, in the order of the registry
EXPORTS = {
    "pd": ExportSpec(laws.PD, None, PD_SIGNALS),
    "esoft": ExportSpec(laws.ESOFT, ESOFT_STATES, ESOFT_SIGNALS),
    "ptadp": ExportSpec(laws.PTADP, PTADP_STATES, PTADP_SIGNALS),
    "lpv_ref9": ExportSpec(laws.SCHEDULED, LPV_STATES, LPV_SIGNALS),
    "lqr": ExportSpec(laws.SCHEDULED, LPV_STATES, LPV_SIGNALS),
    "pdlf": ExportSpec(laws.SCHEDULED, LPV_STATES, LPV_SIGNALS),
    "lti_gains": ExportSpec(laws.SCHEDULED, LPV_STATES, LPV_SIGNALS),
    "lti_systems": ExportSpec(laws.SYSTEMS, LPV_STATES, LPV_SIGNALS, tables=_dc_table),
    "lpv_of": ExportSpec(laws.SYSTEMS, LPV_STATES, LPV_SIGNALS, tables=_flown_dc_table),
}


def export_spec(name: str) -> ExportSpec:
    """The export of controller ``name``.

    Parameters
    ----------
    name : str
        Registry name.

    Returns
    -------
    ExportSpec

    Raises
    ------
    ConfigError
        On ``--controller`` for a controller without a C export.
    """
    if name not in EXPORTS:
        raise ConfigError("--controller", f"has no C export; one of {', '.join(EXPORTS)}", name)
    return EXPORTS[name]


def _schedule_counts(packed) -> dict[str, int]:
    """The sizes the scheduled laws loop over: regions and trim-table rows, and for an LTI
    adapter's :class:`~lpv.controllers.lti_adapter.SystemsTable` its point systems."""
    fields = packed._fields
    if "gains" not in fields or "trim_sweep_rad" not in fields:
        return {}
    counts = {"N_REGIONS": len(packed.gains), "N_TRIM": len(packed.trim_sweep_rad)}
    if "orders" in fields:
        counts["N_SYSTEMS"] = len(packed.orders)
    return counts


def _system_labels(orders) -> list[str]:
    """Entry labels of an LTI adapter's ``matrices``: each system's ``A_j``, ``B_j``, ``C_j``."""
    labels = []
    for j, n in enumerate(int(n) for n in orders):
        for matrix, rows, cols, unit in (
            ("A", n, n, "1/s"),
            ("B", n, 9, "state unit per input unit and s"),
            ("C", 3, n, "N m per state unit"),
        ):
            labels += [
                f"{matrix}{j + 1}[{r}][{c}] [{unit}]" for r in range(rows) for c in range(cols)
            ]
    return labels


def _param_labels(
    name: str | None, packing: Packing, descriptions: dict | None = None
) -> list[str]:
    """``<entry> [unit]``, the unit read from the declaration of the controller ``name``'s
    parameters, or (a value derived from the parameters, every field when ``name`` is None) from
    its description in the record (an entry ``c[1]`` of a vector has the unit of ``c``)."""
    table = parameter_table(name) if name is not None else {}
    descriptions = descriptions or {}
    labels = []
    for entry in packing.names:
        field = entry.split("[")[0]
        row = table.get(field)
        unit = row.unit if row is not None else ""
        text = descriptions.get(field, "").rstrip()
        if row is None and text.endswith("]"):
            unit = text[:-1].rpartition("[")[2]
        labels.append(f"{entry} [{unit}]" if unit else entry)
    return labels


def params_header(controller, prefix: str) -> str:
    """The parameter header: offsets and every value of ``pc``, ``pn`` and ``xc(0)``.

    Parameters
    ----------
    controller : nonlinear.controllers.base.Controller
        The built controller.
    prefix : str
        Its C prefix (``"hmv_pd"``).

    Returns
    -------
    str
        The header's text.
    """
    spec = export_spec(controller.name)
    macro = prefix.upper()
    packed = controller.pack()
    pc = flat_values(packed)
    pn = np.asarray(controller.nominal.pack(), dtype=float)
    lines = [
        f"/* {controller.name}: every parameter of the design, generated by the workbench */",
        f"#ifndef {macro}_PARAMS_H",
        f"#define {macro}_PARAMS_H",
        "#include <math.h>",
        "",
    ]
    lines += layout_lines() + ["", "/* the controller's parameters pc */"]
    layout = record_packing(packed)
    lines += offset_defines(layout, f"{macro}_")
    # a Params record takes its units from the parameters' declaration; a schedule's fields are
    # not parameters (they come from a design) and carry their units in their descriptions
    declared = controller.name if hasattr(type(packed), "derived") else None
    labels = _param_labels(declared, layout, type(packed).descriptions)
    if "matrices" in packed._fields:
        start = layout.offsets["MATRICES"]
        labels[start : start + len(packed.matrices)] = _system_labels(packed.orders)
    counts = _schedule_counts(packed)
    lines += [f"#define {macro}_{key} {value}" for key, value in counts.items()]
    lines += ["/* the controller states xc */"]
    if spec.states is None:
        lines += [f"#define {macro}_NXC 0"]
    else:
        lines += offset_defines(spec.states, f"{macro}_", controller.n_states)
    lines += [
        f"#define {macro}_NXC_STORAGE ({macro}_NXC > 0 ? {macro}_NXC : 1)",
        "/* the logged signals sig */",
    ] + offset_defines(spec.signals, f"{macro}_")
    lines += ["", *value_table(f"{prefix}_pc", f"{macro}_NC", pc, labels), ""]
    lines += [
        "/* the controller's nominal vehicle model pn */",
        *value_table(f"{prefix}_pn", "HMV_NP", pn, packing_labels(MODEL, MODEL_UNITS)),
        "",
    ]
    for name, values, table_labels, what in spec.tables(controller) if spec.tables else ():
        size = f"{macro}_N{name.upper()}"
        lines += [
            f"/* {what} */",
            f"#define {size} {len(values)}",
            *value_table(f"{prefix}_{name}", size, values, table_labels),
            "",
        ]
    xc0 = np.asarray(controller.initial_state(), dtype=float)
    if xc0.size and not spec.law.init:
        lines += [
            "/* the initial controller states xc(0) */",
            *value_table(
                f"{prefix}_xc0", f"{macro}_NXC", xc0, packing_labels(spec.states)[: xc0.size]
            ),
            "",
        ]
    lines += ["#endif", ""]
    return "\n".join(lines)


def interface_header(controller, prefix: str) -> str:
    """The header of the exported functions (module docstring).

    Parameters
    ----------
    controller : nonlinear.controllers.base.Controller
        The built controller.
    prefix : str
        Its C prefix.

    Returns
    -------
    str
        The header's text.
    """
    m = prefix.upper()
    return f"""\
/* {controller.name}: the exported controller, generated by the workbench (C99) */
#ifndef {m}_H
#define {m}_H
#include <stdint.h>
#include "{controller.name}_params.h"

/* the controller's states; the caller owns it */
typedef struct {{
    double xc[{m}_NXC_STORAGE];
}} {prefix}_state;

/* the states at the first measurement y0 */
void {prefix}_init(const double y0[HMV_NY], {prefix}_state *state);
/* the moment command u [N m] and the logged signals at time t [s] */
void {prefix}_output(double t, const double y[HMV_NY], const {prefix}_state *state,
                     double u[3], double sig[{m}_NSIG]);
/* the state derivative dxc at time t [s], with u the command held over the step */
void {prefix}_derivative(double t, const double y[HMV_NY], const {prefix}_state *state,
                         const double u[3], double dxc[{m}_NXC_STORAGE]);
/* one sample of the discrete flight computer: u, sig and next = state + sample_time_s dxc */
void {prefix}_step(double t, const double y[HMV_NY], double sample_time_s,
                   const {prefix}_state *state, double u[3], double sig[{m}_NSIG],
                   {prefix}_state *next);
#endif
"""


def source(controller, prefix: str) -> str:
    """The C99 source of the exported controller.

    Parameters
    ----------
    controller : nonlinear.controllers.base.Controller
        The built controller.
    prefix : str
        Its C prefix.

    Returns
    -------
    str
        The source's text.
    """
    spec = export_spec(controller.name)
    m = prefix.upper()
    if spec.law.init:
        tables = [name for name, *_ in spec.tables(controller)] if spec.tables else []
        init = (
            f"    const double *pc = {prefix}_pc, *pn = {prefix}_pn;\n"
            + "".join(f"    const double *{name} = {prefix}_{name};\n" for name in tables)
            + spec.law.init.replace("@", m)
        )
    elif spec.states is not None:
        init = (
            f"    int i;\n    (void)y0;\n    for (i = 0; i < {m}_NXC; i++) {{\n"
            f"        state->xc[i] = {prefix}_xc0[i];\n    }}\n"
        )
    else:
        init = "    (void)y0;\n    state->xc[0] = 0.0;\n"
    return f"""\
/* {controller.name}: the exported controller, generated by the workbench (C99) */
#include <math.h>
#include <stdint.h>
#include "{controller.name}.h"

{helper_source(spec.law.helpers)}
{spec.law.functions.replace("@", m)}
static void law_output(double t, const double *y, const double *xc, const double *pc,
                       const double *pn, double *u, double *sig)
{{
{spec.law.output.replace("@", m)}}}

static void law_derivative(double t, const double *y, const double *xc, const double *u,
                           const double *pc, const double *pn, double *dxc)
{{
{spec.law.derivative.replace("@", m)}}}

void {prefix}_init(const double y0[HMV_NY], {prefix}_state *state)
{{
{init}}}

void {prefix}_output(double t, const double y[HMV_NY], const {prefix}_state *state,
                     double u[3], double sig[{m}_NSIG])
{{
    law_output(t, y, state->xc, {prefix}_pc, {prefix}_pn, u, sig);
}}

void {prefix}_derivative(double t, const double y[HMV_NY], const {prefix}_state *state,
                         const double u[3], double dxc[{m}_NXC_STORAGE])
{{
    law_derivative(t, y, state->xc, u, {prefix}_pc, {prefix}_pn, dxc);
}}

void {prefix}_step(double t, const double y[HMV_NY], double sample_time_s,
                   const {prefix}_state *state, double u[3], double sig[{m}_NSIG],
                   {prefix}_state *next)
{{
    double dxc[{m}_NXC_STORAGE];
    int i;
    law_output(t, y, state->xc, {prefix}_pc, {prefix}_pn, u, sig);
    law_derivative(t, y, state->xc, u, {prefix}_pc, {prefix}_pn, dxc);
    for (i = 0; i < {m}_NXC; i++) {{
        next->xc[i] = state->xc[i] + sample_time_s * dxc[i];
    }}
    if ({m}_NXC == 0) {{
        next->xc[0] = 0.0;
    }}
}}
"""


def c_prefix(name: str) -> str:
    """The C prefix of controller ``name`` (``hmv_pd``).

    Parameters
    ----------
    name : str
        Registry name.

    Returns
    -------
    str
        ``hmv_<name>``.
    """
    return f"hmv_{name}"


def exported_files(controller) -> dict[str, str]:
    """The exported files of ``controller`` by file name.

    Parameters
    ----------
    controller : nonlinear.controllers.base.Controller
        The built controller (a registered one with a C export, :data:`EXPORTS`).

    Returns
    -------
    dict of str to str
        ``<name>.c``, ``<name>.h`` and ``<name>_params.h``.
    Raises
    ------
    ConfigError
        For a controller without a C export.
    """
    export_spec(controller.name)
    prefix = c_prefix(controller.name)
    return {
        f"{controller.name}_params.h": params_header(controller, prefix),
        f"{controller.name}.h": interface_header(controller, prefix),
        f"{controller.name}.c": source(controller, prefix),
    }


def single_precision_files(controller) -> dict[str, str]:
    """The exported files of ``controller`` in single precision (:mod:`workbench.export_c.single`).

    Parameters
    ----------
    controller : nonlinear.controllers.base.Controller
        The built controller (with a C export).

    Returns
    -------
    dict of str to str
        The same file names as :func:`exported_files`.
    """
    return {name: to_single(text) for name, text in exported_files(controller).items()}


def export_controller(
    controller, out, *, force: bool = False, field: str = "--out", single: bool = False
) -> list[str]:
    """Write the exported files of ``controller`` into the folder ``out``.

    Parameters
    ----------
    controller : nonlinear.controllers.base.Controller
        The built controller.
    out : path-like
        The output folder (:class:`safeio.output_folder.OutputFolder` rule: only the
        workbench's own files are ever replaced).
    force : bool, optional
        Write beside entries the workbench did not write (never over one).
    field : str, optional
        The option the errors name.
    single : bool, optional
        Write the single-precision form (:mod:`workbench.export_c.single`).

    Returns
    -------
    list of str
        The names of the written files.

    Raises
    ------
    ConfigError
        On ``field`` for a folder that holds foreign entries (and not ``force``) or one where a
        file would go; on ``--controller`` for a controller without a C export.
    """
    files = single_precision_files(controller) if single else exported_files(controller)
    folder = OutputFolder(out, field, force=force)
    folder.check_writable(files)
    for name, text in files.items():
        folder.write_bytes(name, text.encode())
    return list(files)
