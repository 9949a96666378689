"""The NMPC's compiled path: the committed right-hand side is what the model generates, each
kernel gives the pure path's numbers (the right-hand side, RK4 with its Jacobians, the condensed
QP's data, the merit, whole solves), and the pure path is taken when numba is missing or
switched off, the run's summary saying which ran."""

from __future__ import annotations

import ast
import inspect
import sys
from pathlib import Path

import numpy as np
import pytest

from sim_core import kernels
from sim_core.config import scenario_from_dict
from sim_core.control import nmpc_kernels
from sim_core.control.mpc_common import discrete_model
from sim_core.kernels import param_vector
from sim_core.record import RunRecorder
from sim_core.twin import Twin
from tests.sim_core.control.test_nmpc import S3, _nmpc, _params, _step_data

numba = pytest.importorskip("numba", reason="the compiled path needs numba (extra 'fast')")


@pytest.fixture
def jit(monkeypatch):
    monkeypatch.delenv(kernels.JIT_ENV, raising=False)
    kern = nmpc_kernels.jit_kernels()
    assert kern is not None
    return kern


def _pure(store, monkeypatch, **mpc):
    with monkeypatch.context() as m:
        m.setenv(kernels.JIT_ENV, "0")
        return _nmpc(store, **mpc)


def _both(monkeypatch):
    """The NMPC on the compiled and on the pure path (built alike) and a solve's data."""
    pure = _pure(_params(), monkeypatch)
    return _nmpc(_params()), pure, _step_data(pure)


def _random_states(rng, k):
    scale = [0.3, 0.05, 0.05, 3.0, 0.5, 0.5, 10.0]
    return rng.normal(size=(k, 7)) * scale + [0, 0, 0, 0, 0, 0, 30]


def test_committed_rhs_is_what_the_model_generates(jit):
    committed = Path(nmpc_kernels.__file__).with_name("_nmpc_rhs.py").read_text()
    assert ast.dump(ast.parse(committed)) == ast.dump(ast.parse(nmpc_kernels.rhs_source()))
    assert jit.rhs_sha256() == jit.RHS_SHA256  # the kernels' cache follows the model


def test_compiled_rhs_is_the_averaged_model(jit):
    fn = nmpc_kernels.rhs_function()
    rng = np.random.default_rng(4)
    out = np.empty(fn.nnz_out(0))
    for bent in (1.5, 5.1):
        th = param_vector(_params(bent).params)
        for x in _random_states(rng, 30):
            u = rng.normal(size=3) * [20.0, 1.0, 0.0] + [0.0, 0.0, rng.uniform()]
            rop = np.array([abs(rng.normal()) * 2e-3])
            jit.averaged_rhs(x, u, rop, th, out)
            want = np.array(fn(x, u, rop, th)).ravel()
            np.testing.assert_allclose(out, want, rtol=1e-13, atol=1e-14)


def test_rk4_with_sensitivities_is_the_discrete_models_step_and_jacobians(jit):
    fn = discrete_model(4)
    rng = np.random.default_rng(5)
    th = param_vector(_params().params)
    xn, z = np.empty(7), np.empty((7, 10))
    work, dk, zs = np.empty((4, jit.RHS)), np.empty((4, 7, 10)), np.empty((7, 10))
    for x in _random_states(rng, 20):
        u = np.array([rng.normal() * 20.0, rng.normal(), rng.uniform()])
        rop = abs(rng.normal()) * 2e-3
        for h in (1.0, 15.0):
            want_x, want_a, want_b = (np.array(v) for v in fn(x, u, rop, h, th))
            jit.rk4_sens(x, u, np.array([rop]), h, 4, th, xn, z, work, dk, zs)
            np.testing.assert_allclose(xn, want_x.ravel(), rtol=1e-14, atol=1e-14)
            np.testing.assert_allclose(z[:, :7], want_a, rtol=1e-11, atol=1e-12)
            np.testing.assert_allclose(z[:, 7:], want_b, rtol=1e-11, atol=1e-12)
            jit.rk4(x, u, np.array([rop]), h, 4, th, xn, work)
            np.testing.assert_allclose(xn, want_x.ravel(), rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("bent", [None, 2.5])
def test_compiled_sqp_data_is_the_pure_functions(jit, monkeypatch, bent):
    fast = _nmpc(_params(bent))
    pure = _pure(_params(bent), monkeypatch)
    assert (fast.kernel, pure.kernel) == ("numba", "casadi")
    data = _step_data(pure)
    rng = np.random.default_rng(6)
    w0 = np.clip(pure._initial_guess(data), pure.lbw, pure.ubw)
    for trial in range(5):
        w = w0 + (0.0 if trial == 0 else 1e-3) * rng.normal(size=w0.size) * np.abs(w0 + 1e-3)
        outs = {}
        for c in (fast, pure):
            for buf in (c.sqp_data, c.merit_data):
                buf.arg("w")[:] = w
                buf.arg("p")[:] = data.vector()
                buf.arg("theta")[:] = param_vector(c.params)
            outs[c.kernel] = (c.sqp_data(), c.merit_data())
        (sf, mf), (sp, mp) = outs["numba"], outs["casadi"]
        names = pure.sqp_data.fn.name_out()[: len(sf)]  # (its m_z, m_b, m_0: see below)
        for name, a, b in zip(names, sf, sp[: len(sf)], strict=True):
            a = np.asarray(a).ravel(order="F")  # the (nd, ·) views as column-major nonzeros
            scale = max(1.0, float(np.max(np.abs(b))))
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * scale, err_msg=name)
        np.testing.assert_allclose(mf[0], mp[0], rtol=1e-13)
        np.testing.assert_allclose(mf[1], mp[1], rtol=0, atol=1e-12)


def test_compiled_qp_step_is_the_pure_paths(jit, monkeypatch):
    """An SQP iteration's step on both paths: dw, ∇f·dw, the violation, f and the largest
    multiplier (the compiled path's from one backward solve after the QP, the pure path's from
    its m_z, m_b, m_0)."""
    fast, pure, data = _both(monkeypatch)
    rng = np.random.default_rng(8)
    w0 = pure._initial_guess(data)
    for trial in range(5):
        w = w0 + (0.0 if trial == 0 else 1e-3) * rng.normal(size=w0.size) * np.abs(w0 + 1e-3)
        w = np.clip(w, pure.lbw, pure.ubw)
        sf, sp = (c._prepare(data.vector())[0](w) for c in (fast, pure))
        scale = float(np.max(np.abs(sp[0])))
        np.testing.assert_allclose(sf[0], sp[0], rtol=0, atol=1e-9 * scale)
        assert sf[3] == pytest.approx(sp[3], rel=1e-12)
        assert sf[1] == pytest.approx(sp[1], rel=1e-8, abs=1e-12)
        assert sf[2] == pytest.approx(sp[2], rel=1e-9, abs=1e-12)
        assert sf[4] == pytest.approx(sp[4], rel=1e-8) and sp[4] > 0.0


def test_compiled_shifted_guess_is_the_pure_paths(jit, monkeypatch):
    fast, pure, data = _both(monkeypatch)
    rng = np.random.default_rng(9)
    for _ in range(10):
        w = rng.normal(size=pure.nw) * 0.5
        w[pure.iu : pure.iu + 3 * pure.c : 3] = rng.normal(size=pure.c) * 90.0  # ω_td, RPM
        for c in (fast, pure):
            c.w = w
        data.x0[3] = rng.normal() * 20.0  # the roll some turns away
        want = pure._initial_guess(data)
        np.testing.assert_allclose(fast._initial_guess(data), want, rtol=0, atol=1e-12)


def test_compiled_solves_are_the_pure_paths(jit, monkeypatch):
    """A sequence of warm-started solves: each move agrees to 1e-9 of its bound."""
    fast, pure, data = _both(monkeypatch)
    rng = np.random.default_rng(7)
    for _ in range(15):
        res = [c._solve(data) for c in (fast, pure)]
        assert res[0].ok and res[1].ok
        assert res[0].status == res[1].status and res[0].iterations == res[1].iterations
        assert np.all(np.abs(res[0].u0 - res[1].u0) <= 1e-9 * fast.hi), (res[0].u0, res[1].u0)
        np.testing.assert_allclose(fast.w, pure.w, rtol=0, atol=1e-9)
        data.x0 = data.x0 + rng.normal(size=7) * [1e-4, 1e-4, 1e-4, 0.05, 1e-3, 1e-3, 0.3]
        data.u_prev = res[1].u0


def _summary_kernel(sc) -> tuple[str, str | None]:
    tw = Twin(sc)
    return tw.directional.kernel, RunRecorder(tw.info).summary()["controller_kernel"]


S3_NMPC = {"targets": S3, "controller": {"kind": "nmpc"}}


def test_summary_says_the_compiled_path_ran(jit):
    assert _summary_kernel(scenario_from_dict(S3_NMPC)) == ("numba", "numba")


def test_pure_path_when_the_jit_is_switched_off(monkeypatch):
    monkeypatch.setenv(kernels.JIT_ENV, "0")
    assert nmpc_kernels.jit_kernels() is None
    assert _summary_kernel(scenario_from_dict(S3_NMPC)) == ("casadi", "casadi")


def test_pure_path_when_numba_is_missing(monkeypatch):
    monkeypatch.delenv(kernels.JIT_ENV, raising=False)
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba raises ImportError
    monkeypatch.delitem(sys.modules, "sim_core.control._nmpc_jit", raising=False)
    assert nmpc_kernels.jit_kernels() is None
    assert _summary_kernel(scenario_from_dict(S3_NMPC)) == ("casadi", "casadi")


def test_pure_path_when_the_scenario_asks_for_it(jit):
    d = {**S3_NMPC, "controller": {"kind": "nmpc", "mpc": {"nmpc_kernel": "pure"}}}
    assert _summary_kernel(scenario_from_dict(d)) == ("casadi", "casadi")


def test_the_sparse_qp_and_the_pid_have_no_compiled_path(jit):
    d = {**S3_NMPC, "controller": {"kind": "nmpc", "mpc": {"nmpc_qp": "sparse"}}}
    assert _summary_kernel(scenario_from_dict(d)) == ("casadi", "casadi")
    assert Twin(scenario_from_dict({"targets": S3})).info.controller_kernel is None


def test_a_regenerated_rhs_leaves_no_stale_compiled_kernels(monkeypatch):
    """numba's cache is keyed by the kernels' file alone: when the right-hand side's text no
    longer has the hash the kernels carry, the compiled path is unavailable (pure path)."""
    monkeypatch.delenv(kernels.JIT_ENV, raising=False)
    monkeypatch.delitem(sys.modules, "sim_core.control._nmpc_jit", raising=False)
    real = inspect.getsource
    monkeypatch.setattr(inspect, "getsource", lambda obj: real(obj) + "\n# regenerated\n")
    assert nmpc_kernels.jit_kernels() is None


def test_qp_certificate_accepts_the_solvers_optimum_and_nothing_else(jit):
    """The compiled path certifies a QP solve by its KKT conditions instead of asking the solver
    for its statistics: the solver's optimum passes; a moved x, a multiplier of the wrong sign
    or one on an inactive bound does not."""
    c = _nmpc(_params())
    data = _step_data(c)
    w = c._initial_guess(data)
    qp_step, _ = c._prepare(data.vector())
    assert not isinstance(qp_step(w), str)
    assert c._certify()
    qp = c.qp
    lam_a, lam_x = qp.out("lam_a"), qp.out("lam_x")
    assert np.any(lam_a != 0.0) or np.any(lam_x != 0.0)  # some bound or band row active
    x = qp.out("x")
    for arr, i, value in [
        (x, 0, x[0] + 1e-3 * (1.0 + abs(x[0]))),  # not stationary any more
        (lam_a if np.any(lam_a) else lam_x, None, None),  # an active multiplier's sign flipped
        (lam_x, int(np.argmin(np.abs(lam_x))), 1.0),  # a multiplier on an inactive bound
    ]:
        j = i if i is not None else int(np.argmax(np.abs(arr)))
        old = arr[j]
        arr[j] = -old if value is None else value
        assert not c._certify()
        arr[j] = old
    assert c._certify()


def test_box_qp_gives_the_dense_solvers_optimum_or_declines(jit):
    """The compiled path's QP solver for the bounds alone: on an SQP iteration's QP it finds the
    optimum daqp finds (cold and warm-started, certified); when a WOB-band row binds it declines
    (False), and daqp solves that QP."""
    c = _nmpc(_params())
    data = _step_data(c)
    c._prepare(data.vector())
    c.sqp_data.qp_data(c._initial_guess(data))
    qp, nz, nb = c.qp, c.nz, 2 * c.n
    qp.arg("lam_a0")[:] = 0.0
    qp.arg("lam_x0")[:] = 0.0
    qp()
    assert qp.stats()["success"]
    want = [qp.out(k).copy() for k in ("x", "lam_a", "lam_x")]
    assert np.any(want[2] != 0.0) and not np.any(want[1] != 0.0)  # bounds bind, no band row
    for warm in (False, True):
        qp.out("x")[:] = np.nan
        c._bounds_held[:] = np.sign(want[2]) if warm else 0
        assert c._box_qp() and c._certify()
        for k, v in zip(("x", "lam_a", "lam_x"), want, strict=True):
            np.testing.assert_allclose(qp.out(k), v, rtol=0, atol=1e-8 * (1 + np.abs(v).max()))
    ax = qp.arg("a").reshape(nz, nb).T @ qp.out("x")
    qp.arg("uba")[0] = ax[0] - 0.1 * (1.0 + abs(ax[0]))  # the band's first row now binds
    qp.arg("lba")[0] = min(qp.arg("lba")[0], qp.arg("uba")[0])
    c._bounds_held[:] = 0
    assert not c._box_qp()
    qp()
    assert qp.stats()["success"] and np.any(qp.out("lam_a") != 0.0)
