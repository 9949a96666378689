"""Fast kernels generated from the one model (`model.derivative`), never written a second time.

`derivative` is traced once with CasADi symbols (states, inputs, ROP and the model parameters as
inputs) and its expression graph is emitted as straight-line Python over floats: the forward
Euler step x⁺ = x + dt·f(x, u, ROP) the plant takes every tick, kept in `sim_core/_euler_kernel.py`
(`python -m sim_core.kernels > sim_core/_euler_kernel.py` regenerates it; a test checks it is
what the model generates). numba compiles it when numba is installed (`pip install
drilltwin[fast]`) and `DRILLTWIN_JIT` is not "0"; otherwise the plant uses `model.derivative`
itself (the pure path). Model parameters enter as a vector (`param_vector`), so one kernel
serves every bent angle.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable

import casadi as ca
import numpy as np

from sim_core import _euler_kernel, imu_reading, model
from sim_core import plant_step as ps
from sim_core.model import N_STATES, ModelParams, derivative

PARAM_FIELDS = tuple(f.name for f in dataclasses.fields(ModelParams))
N_MODEL_PARAMS = len(PARAM_FIELDS)
JIT_ENV = "DRILLTWIN_JIT"  # "0": never use numba (the plain-Python kernel runs)


def param_vector(params: ModelParams) -> np.ndarray:
    """The model parameters as one vector (the order of `PARAM_FIELDS`)."""
    return np.array([float(getattr(params, k)) for k in PARAM_FIELDS])


PARAM_DTYPE = np.dtype([(k, np.float64) for k in PARAM_FIELDS])


def param_record(params: ModelParams) -> np.ndarray:
    """The model parameters as a one-element structured array: its element `[0]` is a record
    whose fields a compiled kernel reads as the model's functions read `params.<field>` (numba
    takes no dataclass; a record array is passed faster than a tuple). `.view(np.recarray)`
    gives plain Python the same attribute access."""
    rec = np.zeros(1, dtype=PARAM_DTYPE)
    for k in PARAM_FIELDS:
        rec[0][k] = float(getattr(params, k))
    return rec


def symbolic_params(name: str = "theta") -> tuple[ca.SX, ModelParams]:
    """A symbol for `param_vector` and the ModelParams whose fields are its entries, so the
    functions built from it take the parameters as an input (a new bent angle needs no rebuild)."""
    th = ca.SX.sym(name, N_MODEL_PARAMS)
    return th, ModelParams(**{k: th[i] for i, k in enumerate(PARAM_FIELDS)})


_BINARY = {
    ca.OP_ADD: "{} + {}",
    ca.OP_SUB: "{} - {}",
    ca.OP_MUL: "{} * {}",
    ca.OP_DIV: "{} / {}",
    ca.OP_FMIN: "min({}, {})",
    ca.OP_FMAX: "max({}, {})",
    ca.OP_POW: "{} ** {}",
    ca.OP_ATAN2: "math.atan2({}, {})",
    ca.OP_LT: "(1.0 if {} < {} else 0.0)",  # comparisons: the derivatives of fmin/fmax
    ca.OP_LE: "(1.0 if {} <= {} else 0.0)",
    ca.OP_IF_ELSE_ZERO: "({1} if {0} != 0.0 else 0.0)",
}
_UNARY = {
    ca.OP_NEG: "-{}",
    ca.OP_SQ: "{0} * {0}",
    ca.OP_TWICE: "{0} + {0}",
    ca.OP_INV: "1.0 / {}",
    ca.OP_SIN: "math.sin({})",
    ca.OP_COS: "math.cos({})",
    ca.OP_TAN: "math.tan({})",
    ca.OP_SQRT: "math.sqrt({})",
    ca.OP_ASIN: "math.asin({})",
    ca.OP_ASSIGN: "{}",
}


def python_source(fn: ca.Function, name: str) -> str:
    """Straight-line Python for an SX Function of vector inputs and vector outputs:
    `name(in_0, …, in_k, out)` writes the output's nonzeros into `out` (floats and `math`);
    with several outputs `name(in_0, …, in_k, out0, out1, …)`, one array each."""
    args = [f"a{i}" for i in range(fn.n_in())]
    outs = ["out"] if fn.n_out() == 1 else [f"out{j}" for j in range(fn.n_out())]
    lines = [f"def {name}({', '.join(args + outs)}):"]
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        o = fn.instruction_output(k)
        i = fn.instruction_input(k)
        if op == ca.OP_INPUT:
            lines.append(f"    w{o[0]} = a{i[0]}[{i[1]}]")
        elif op == ca.OP_OUTPUT:
            lines.append(f"    {outs[o[0]]}[{o[1]}] = w{i[0]}")
        elif op == ca.OP_CONST:
            lines.append(f"    w{o[0]} = {float(fn.instruction_constant(k))!r}")
        elif op in _BINARY:
            lines.append(f"    w{o[0]} = " + _BINARY[op].format(f"w{i[0]}", f"w{i[1]}"))
        elif op in _UNARY:
            lines.append(f"    w{o[0]} = " + _UNARY[op].format(f"w{i[0]}"))
        else:
            raise NotImplementedError(f"CasADi operation {op} has no Python form")
    return "\n".join(lines) + "\n"


def euler_function() -> ca.Function:
    """x⁺ = x + dt·derivative(x, u, params, ROP) as an SX Function (x, u, rop, dt, theta)."""
    x = ca.SX.sym("x", N_STATES)
    u = ca.SX.sym("u", 2)
    rop = ca.SX.sym("rop")
    dt = ca.SX.sym("dt")
    th, params = symbolic_params()
    xn = x + dt * derivative(x, u, params, rop)
    return ca.Function("euler", [x, u, rop, dt, th], [xn], ["x", "u", "rop", "dt", "theta"], ["xn"])


def euler_source() -> str:
    """The generated source of the plant's Euler step (the text of `sim_core/_euler_kernel.py`):
    `euler_step(x, u, rop_dt, theta, out)` with x (7,), u (2,) RPM, rop_dt = [ROP m/s, dt s],
    theta = `param_vector(params)`, writing x⁺ into out (7,)."""
    fn = euler_function()
    x, u, rop_dt, th = ca.SX.sym("x", 7), ca.SX.sym("u", 2), ca.SX.sym("rd", 2), fn.sx_in(4)
    flat = ca.Function("euler_flat", [x, u, rop_dt, th], fn.call([x, u, rop_dt[0], rop_dt[1], th]))
    head = (
        '"""Generated by `python -m sim_core.kernels` from `model.derivative`: do not edit (a test\n'
        'checks that this is what the model generates)."""\n\nimport math  # noqa: F401\n\n\n'
    )
    return head + python_source(flat, "euler_step")


def jit_available() -> bool:
    """numba importable and not switched off (`DRILLTWIN_JIT=0`)."""
    if os.environ.get(JIT_ENV, "1") == "0":
        return False
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


_JITTED: dict[str, Callable] = {}


def jitted(name: str, fn: Callable) -> Callable | None:
    """`fn` (a generated kernel) compiled by numba, or None when numba is unavailable or switched
    off. Compiled once per process; numba caches the machine code on disk (next to the module,
    or in NUMBA_CACHE_DIR)."""
    if not jit_available():
        return None
    if name not in _JITTED:
        import numba

        _JITTED[name] = numba.njit(cache=True)(fn)
    return _JITTED[name]


def checked_kernel(
    name: str, fn: Callable, calls: tuple[Callable, ...], probe: Callable[[Callable], bool]
) -> Callable | None:
    """`fn` (plain Python over numbers) compiled by numba with the functions it `calls`, or None
    when numba is unavailable or switched off.

    numba's disk cache is keyed to `fn`'s own file, not to the files of what it calls, so a
    cached kernel is checked once a process by `probe(kernel)` (True: it gives `fn`'s numbers
    bit for bit): one that does not (or fails to load) is compiled afresh into an emptied cache
    (and, were it still unequal, not used)."""
    if not jit_available():
        return None
    if name not in _JITTED:
        import numba
        from numba.extending import register_jitable

        for called in calls:
            register_jitable(called)
        kern = numba.njit(cache=True)(fn)
        if not _agrees(probe, kern):
            # a stale or unreadable cache: emptied, compiled afresh (and cached again)
            kern = numba.njit(cache=True)(fn)
            kern._cache.flush()
            kern = kern if _agrees(probe, kern) else None
        _JITTED[name] = kern
    return _JITTED[name]


def _agrees(probe: Callable[[Callable], bool], kern: Callable) -> bool:
    """The probe's verdict, False too when the kernel cannot run (e.g. a disk cache written by
    other code fails to load)."""
    try:
        return probe(kern)
    except Exception:  # noqa: BLE001 - any failure of a cached kernel means: compile afresh
        return False


def plant_kernel() -> Callable | None:
    """`plant_step.plant_step` compiled by numba (the model's functions it calls compiled with
    it), or None when numba is unavailable or switched off (see `checked_kernel`)."""
    calls = (
        _euler_kernel.euler_step,
        model.hoist_speed_m_s,
        model.load_cell_wob,
        ps.slew,
        ps.rop_and_torque,
    )
    return checked_kernel("plant", ps.plant_step, calls, _plant_probe)


def _plant_probe(kern: Callable) -> bool:
    """The compiled plant tick gives the plain function's numbers on a drilling probe state."""
    rng = np.random.default_rng(7)
    theta = rng.uniform(0.1, 1.0, N_MODEL_PARAMS)
    c = rng.uniform(0.1, 1.0, ps.N_CONST)
    c[ps.DT], c[ps.SPINUP], c[ps.NOISY], c[ps.ROP_THESIS] = 0.1, 0.0, 1.0, 0.0
    s0 = rng.uniform(0.0, 1.0, ps.N_STATE)
    s0[ps.P_HM], s0[ps.L_DRILLED], s0[ps.JAMMED] = 1.0, 0.5, 0.0
    x0 = np.abs(rng.normal(size=7))
    normals = rng.normal(size=6)
    rec = np.zeros(1, dtype=PARAM_DTYPE)
    rec[0] = tuple(theta.tolist())
    out = []
    for fn, params in ((ps.plant_step, rec.view(np.recarray)), (kern, rec)):
        args = (np.array([50.0, 1.0, 1.0]), c, theta, params, normals)
        s, x = s0.copy(), np.empty(7)
        k = fn(s, x0.copy(), *args, 0, np.zeros(2), np.zeros(2), x)
        out.append((s, x, k))
    (sa, xa, ka), (sb, xb, kb) = out
    return ka == kb == 6 and np.array_equal(sa, sb) and np.array_equal(xa, xb)


def imu_kernel() -> Callable | None:
    """`imu_reading.thesis_reading` compiled by numba, or None when numba is unavailable or
    switched off (see `checked_kernel`)."""
    calls = (imu_reading.tilt_vector, imu_reading.tilt_angles)
    return checked_kernel("imu", imu_reading.thesis_reading, calls, _imu_probe)


def _imu_probe(kern: Callable) -> bool:
    """The compiled IMU reading gives the plain function's numbers on random attitudes."""
    rng = np.random.default_rng(11)
    normals = rng.normal(size=4 * 64)
    bias = rng.normal(0.0, 0.01, 3)
    args = (0.002, 0.01, 0.003)  # the roll bias, the accelerometer's and the roll's noise σ
    k_plain = k_kern = 0
    for att in rng.uniform(-1.5, 1.5, (64, 3)).tolist():
        *a, k_plain = imu_reading.thesis_reading(*att, bias.tolist(), *args, normals, k_plain)
        *b, k_kern = kern(*att, bias, *args, normals, k_kern)
        if a != b or k_plain != k_kern:
            return False
    return True


def euler_kernel() -> Callable | None:
    """The numba-compiled Euler step (see `euler_source`), or None when numba is unavailable
    or switched off."""
    return jitted("euler", _euler_kernel.euler_step)


if __name__ == "__main__":
    print(euler_source(), end="")
