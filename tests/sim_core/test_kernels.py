"""The generated kernels: the committed source is what the model generates, the compiled Euler
step gives the model's numbers, and the compiled path is switched off or missing cleanly."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import numpy as np
import pytest

from sim_core import kernels
from sim_core.config import scenario_from_dict
from sim_core.model import ModelParams, derivative

S3 = [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5], [0.20, 0.05, 0.8]]
numba = pytest.importorskip("numba", reason="the compiled path needs numba (extra 'fast')")


@pytest.fixture
def jit_on(monkeypatch):
    """The compiled kernels whatever `DRILLTWIN_JIT` says (these tests are about them; CI's pure
    stage switches the JIT off for the rest)."""
    monkeypatch.delenv(kernels.JIT_ENV, raising=False)


def test_committed_kernel_is_what_the_model_generates():
    committed = Path(kernels.__file__).with_name("_euler_kernel.py").read_text()
    assert ast.dump(ast.parse(committed)) == ast.dump(ast.parse(kernels.euler_source()))


def test_compiled_euler_step_is_the_model(jit_on):
    kern = kernels.euler_kernel()
    assert kern is not None
    rng = np.random.default_rng(3)
    for bent in (1.5, 2.5, 5.1):  # one kernel for every bent angle: the parameters are inputs
        p = ModelParams.from_scenario(scenario_from_dict({"targets": S3}), bent_angle_deg=bent)
        th = kernels.param_vector(p)
        for _ in range(50):
            x = rng.normal(size=7) * [0.3, 0.05, 0.05, 3.0, 0.5, 0.5, 10.0] + [0, 0, 0, 0, 0, 0, 30]
            u = rng.normal(size=2) * [20.0, 1.0]
            rop, dt = abs(rng.normal()) * 2e-3, 0.1
            out = np.empty(7)
            kern(x, u, np.array([rop, dt]), th, out)
            want = x + dt * derivative(x, (u[0], u[1]), p, rop)
            np.testing.assert_allclose(out, want, rtol=1e-14, atol=1e-15)


def test_jit_switched_off_by_the_environment(monkeypatch):
    monkeypatch.setenv(kernels.JIT_ENV, "0")
    assert not kernels.jit_available()
    assert kernels.euler_kernel() is None


def test_missing_numba_means_no_compiled_kernel(monkeypatch):
    monkeypatch.delenv(kernels.JIT_ENV, raising=False)
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba raises ImportError
    assert not kernels.jit_available()
    assert kernels.euler_kernel() is None


def test_committed_ekf_kernel_is_what_the_model_generates():
    from sim_core import estimation

    committed = Path(kernels.__file__).with_name("_ekf_kernel.py").read_text()
    assert ast.dump(ast.parse(committed)) == ast.dump(ast.parse(estimation.ekf_step_source()))


def test_ekf_kernel_switched_off_or_missing_leaves_the_casadi_step(monkeypatch):
    from sim_core.estimation import ekf_kernel

    monkeypatch.setenv(kernels.JIT_ENV, "0")
    assert ekf_kernel() is None
    monkeypatch.delenv(kernels.JIT_ENV)
    monkeypatch.setitem(sys.modules, "numba", None)
    assert ekf_kernel() is None


def test_plant_kernel_is_probed_against_the_plain_tick(jit_on):
    pytest.importorskip("numba", reason="the compiled path needs numba (extra 'fast')")
    kern = kernels.plant_kernel()
    assert kern is not None and kernels._agrees(kernels._plant_probe, kern)

    def off_by_rounding(s, x, *rest):
        k = kern(s, x, *rest)
        rest[-1][0] = np.nextafter(rest[-1][0], np.inf)  # x_out: one ulp off
        return k

    assert not kernels._agrees(kernels._plant_probe, off_by_rounding)


def test_plant_kernel_that_fails_to_load_is_compiled_afresh(jit_on, monkeypatch):
    pytest.importorskip("numba", reason="the compiled path needs numba (extra 'fast')")
    real, calls = kernels._plant_probe, []

    def probe(kern):
        calls.append(kern)
        if len(calls) == 1:  # as a disk cache written by other code does
            raise AttributeError("Can't get attribute 'OldType' on <module 'sim_core.kernels'>")
        return real(kern)

    monkeypatch.setattr(kernels, "_plant_probe", probe)
    monkeypatch.delitem(kernels._JITTED, "plant", raising=False)
    kern = kernels.plant_kernel()
    assert kern is not None and len(calls) == 2 and calls[1] is kern


def test_imu_kernel_is_probed_against_the_plain_reading(jit_on):
    pytest.importorskip("numba", reason="the compiled path needs numba (extra 'fast')")
    kern = kernels.imu_kernel()
    assert kern is not None and kernels._agrees(kernels._imu_probe, kern)

    def off_by_rounding(*args):
        ph, th, ps, k = kern(*args)
        return ph, np.nextafter(th, np.inf), ps, k

    assert not kernels._agrees(kernels._imu_probe, off_by_rounding)
    assert not kernels._agrees(kernels._imu_probe, lambda *a: kern(*a)[:3] + (0,))


def test_imu_kernel_switched_off_or_missing_is_none(monkeypatch):
    monkeypatch.setenv(kernels.JIT_ENV, "0")
    assert kernels.imu_kernel() is None
    monkeypatch.delenv(kernels.JIT_ENV)
    monkeypatch.setitem(sys.modules, "numba", None)
    assert kernels.imu_kernel() is None
