"""Software in the loop: the exported C flown in the simulator's compiled loop.

:func:`sil_controller` wraps a :class:`~workbench.export_c.build.CompiledController` as a
:class:`~nonlinear.controllers.base.Controller` whose compiled ``output`` and ``derivative``
call the C functions. The simulator then flies it exactly as it flies the Python controller: the
same sampling, hold, delay, sensor noise and state update of the flight computer, the same
signals, metrics and result. The C reads its own compiled-in parameters (the exported header),
not the arrays the simulator passes.

One compiled loop serves every export. The addresses of the loaded C functions are the SIL
controller's packed parameters ``pc`` (the array the simulator passes to the controller's
compiled functions at run time), and :func:`call_c` calls the function at such an address. No
address is a compile-time constant, so the loop is compiled once and afterwards loaded from the
compiled-code cache, whichever controller is exported and however often it is compiled.

:func:`simulate_sil` exports, compiles, loads and flies in one call.
"""

from __future__ import annotations

import ctypes

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from nonlinear._jit import jit
from nonlinear.controllers.base import Controller
from nonlinear.simulator import simulate
from workbench.export_c.build import CompiledController
from workbench.export_c.export import exported_files, single_precision_files

#: entries of the SIL controller's ``pc``: the addresses of the C ``output`` and ``derivative``
PC_OUTPUT, PC_DERIVATIVE = 0, 1
#: the largest address a float64 holds exactly
_EXACT_ADDRESS = 2**53


@intrinsic
def call_c(typingctx, address, t, a, b, c, d):
    """Call ``void f(double t, void *a, void *b, void *c, void *d)`` at ``address``.

    Parameters
    ----------
    address : int
        The C function's address.
    t : float
        Its first argument, the time [s].
    a, b, c, d : int
        Its pointer arguments, as addresses (``array.ctypes.data``).
    """
    integers = (address, a, b, c, d)
    if not all(isinstance(x, types.Integer) for x in integers) or t != types.float64:
        return None
    signature = types.void(address, t, a, b, c, d)

    def codegen(context, builder, sig, args):
        pointer = ir.IntType(8).as_pointer()
        function_type = ir.FunctionType(ir.VoidType(), [ir.DoubleType()] + [pointer] * 4)
        function = builder.inttoptr(args[0], function_type.as_pointer())
        builder.call(function, [args[1]] + [builder.inttoptr(x, pointer) for x in args[2:]])
        return context.get_dummy_value()

    return signature, codegen


@jit
def _output(t, y, xc, pc, pn, sig):
    """The C ``output`` at the address ``pc[PC_OUTPUT]``: the command u [N m] (sig written)."""
    u = np.empty(3)
    call_c(int(pc[PC_OUTPUT]), t, y.ctypes.data, xc.ctypes.data, u.ctypes.data, sig.ctypes.data)
    return u


@jit
def _derivative(t, y, xc, u, pc, pn):
    """The C ``derivative`` at the address ``pc[PC_DERIVATIVE]``: dxc."""
    dxc = np.empty(xc.size)
    call_c(int(pc[PC_DERIVATIVE]), t, y.ctypes.data, xc.ctypes.data, u.ctypes.data, dxc.ctypes.data)
    return dxc


@jit
def _output_and_derivative(t, y, xc, pc, pn, sig):
    """The C ``output`` and ``derivative`` at one measurement."""
    u = _output(t, y, xc, pc, pn, sig)
    return u, _derivative(t, y, xc, u, pc, pn)


def _address(function) -> float:
    """The address of a loaded C function as the float64 that holds it exactly."""
    address = ctypes.cast(function, ctypes.c_void_p).value
    if not 0 < address < _EXACT_ADDRESS:  # user-space addresses of 64-bit systems are < 2^48
        raise OverflowError(f"the C function's address {address:#x} exceeds 2^53")
    return float(address)


def sil_controller(
    controller, compiled: CompiledController | None = None, *, single: bool = False
) -> Controller:
    """The exported C of ``controller`` as a controller the simulator flies.

    Parameters
    ----------
    controller : nonlinear.controllers.base.Controller
        The built Python controller: its name, parameters, states, signals and scenario check
        are kept.
    compiled : CompiledController, optional
        Its compiled export (default: the one of an identical earlier export in this process,
        else exported and compiled here).
    single : bool, optional
        Without ``compiled``: fly the single-precision build (:mod:`workbench.export_c.single`).

    Returns
    -------
    nonlinear.controllers.base.Controller
        A controller whose compiled functions call the C ones; its initial states come from the
        C ``init``, its ``pack()`` is the addresses of the C functions.
    """
    if compiled is None:
        files = single_precision_files(controller) if single else exported_files(controller)
        key = (single, tuple(files.items()))
        compiled = _COMPILED.get(key) or _COMPILED.setdefault(
            key, CompiledController(controller, single)
        )
    sil_class = _CLASSES.get(type(controller)) or _CLASSES.setdefault(
        type(controller), _sil_class(type(controller))
    )
    sil = object.__new__(sil_class)
    sil.__dict__.update(controller.__dict__)
    sil.python_controller = controller
    sil.compiled = compiled  # keeps the library loaded while the controller lives
    sil.addresses = np.array([_address(compiled.c_output), _address(compiled.c_derivative)])
    return sil


#: exported files -> their compiled library, one per export and process
_COMPILED: dict = {}
#: Python controller class -> its SIL class
_CLASSES: dict = {}


def _sil_class(python_class):
    """A subclass of ``python_class`` whose compiled functions call the C at ``pc``'s addresses.

    Every SIL class has the same name and the same compiled functions, so the simulator's loop
    of one is the loop of all: compiled once, then loaded from the compiled-code cache.
    """

    class SilController(python_class):
        """The exported C of one controller, in the loop."""

        def pack(self) -> np.ndarray:
            return self.addresses

        def initial_state_at(self, y0: np.ndarray) -> np.ndarray:
            return self.compiled.init(y0)

    SilController.output = staticmethod(_output)
    SilController.derivative = staticmethod(_derivative)
    SilController.output_and_derivative = staticmethod(_output_and_derivative)
    return SilController


def simulate_sil(scenario, controller, *, single: bool = False, **options):
    """Fly the exported C of ``controller`` on ``scenario`` (:func:`nonlinear.simulator.simulate`).

    Parameters
    ----------
    scenario : nonlinear.scenario.Scenario
        The scenario.
    controller : nonlinear.controllers.base.Controller
        The built Python controller whose export is flown.
    single : bool, optional
        Fly the single-precision build.
    **options
        Options of :func:`nonlinear.simulator.simulate` (``log_every``, ``stream``...).

    Returns
    -------
    nonlinear.result.SimResult
        The run; ``meta["sil"]`` is ``"float64"`` or ``"float32"``.
    """
    result = simulate(scenario, sil_controller(controller, single=single), **options)
    result.meta["sil"] = "float32" if single else "float64"
    return result
