"""Linear MPC for directional drilling (thesis §6.5.3, §7.3.2, §8.2.2; SPEC §7).

The prediction model (`mpc_common`: the one model averaged over rotate/slide, inputs
[ω_td, ω_hm, f]) is linearised with CasADi — at the current estimate and the last move each step
(`linearise: each_step`), or once at the first directional step as the thesis did (`once`):

    x_{k+1} = F(x̄, ū) + A·(x_k − x̄) + B·(u_k − ū),   A = ∂F/∂x, B = ∂F/∂u at (x̄, ū).

With the states eliminated (condensed; the decision is the c moves, 3·c numbers) the objective of
`mpc_common.residuals` is r(U) ≈ r(U₀) + J·(U − U₀) (exact for every term but the two terminal
ones, linearised at the warm start U₀ = the last solution shifted), so each step solves the QP

    min ½·Uᵀ(JᵀJ + ρI)U + (Jᵀ(r₀ − J·U₀))ᵀU   s.t.  u_min ≤ u_k ≤ u_max

with a QP solver through CasADi's `conic` (qrqp by default; osqp and qpoases selectable — see
benchmarks/bench_mpc_speed.py for the measured times), warm-started from U₀. The model
parameters are an input of the QP-data Function (read from the ParamStore at each solve), so a
new bent angle reaches the controller without a rebuild.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from sim_core.averaged_model import rk4_step
from sim_core.config import MPCConfig
from sim_core.control.mpc_common import (
    NU,
    NzBuffer,
    PredictiveController,
    SolveResult,
    StepData,
    discrete_model,
    move_for_step,
    n_par,
    residuals,
    split_par,
    step_lengths,
)
from sim_core.kernels import param_vector, symbolic_params
from sim_core.model import N_STATES

_RHO = 1e-8  # Tikhonov term: keeps H positive definite


def _conic_opts(solver: str) -> dict:
    if solver == "qrqp":
        return {
            "print_iter": False,
            "print_header": False,
            "print_info": False,
            "error_on_fail": False,
        }
    if solver == "osqp":
        return {
            "osqp": {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7, "polish": False},
            "warm_start_primal": True,
            "error_on_fail": False,
        }
    return {"printLevel": "none", "sparse": False, "error_on_fail": False}


_SYMBOLIC: dict[tuple[str, float], tuple[ca.Function, ca.Function]] = {}


def _symbolic(cfg: MPCConfig, hm_limit_rpm: float) -> tuple[ca.Function, ca.Function]:
    """(the discrete prediction model `discrete_model`, the QP-data Function), built once per
    (MPC configuration, HM speed limit) in a process: the model parameters are an input of both,
    so the planner's runs of one option (seeds, bent angles) share them. A controller gives them
    its own buffers."""
    key = (cfg.model_dump_json(), float(hm_limit_rpm))
    if key not in _SYMBOLIC:
        _SYMBOLIC[key] = (discrete_model(cfg.substeps), _qp_data(cfg, hm_limit_rpm))
    return _SYMBOLIC[key]


def _qp_data(cfg: MPCConfig, hm_limit_rpm: float) -> ca.Function:
    """The Function (U₀, p, x̄, ū, rop, θ) → (H, g) of the condensed QP (module docstring)."""
    n, c = cfg.prediction_horizon, min(cfg.control_horizon, cfg.prediction_horizon)
    hs = step_lengths(cfg)
    nv = NU * c
    U0 = ca.SX.sym("U0", nv)
    P = ca.SX.sym("p", n_par(n))
    th, params = symbolic_params()
    x_lin = ca.SX.sym("x_lin", N_STATES)
    u_lin = ca.SX.sym("u_lin", NU)
    rop_lin = ca.SX.sym("rop_lin")
    # the linearisation, one per distinct step length: (F(x̄, ū), A, B) at (x̄, ū)
    lins = {}
    for h in (cfg.ts_s, cfg.tail_step_s):
        xn = rk4_step(x_lin, u_lin, params, rop_lin, h, cfg.substeps)
        lins[h] = (xn, ca.jacobian(xn, x_lin), ca.jacobian(xn, u_lin))
    par = split_par(P, n)
    # the condensed prediction is affine in U: r(U) = r(U₀) + J·(U − U₀) for all terms but
    # the terminal ones, which are linearised at U₀
    U = ca.SX.sym("U", nv)
    us = [U[NU * j : NU * (j + 1)] for j in range(c)]
    xs = []
    x = par["x0"]
    for k in range(n):
        f_lin, A, B = lins[hs[k]]
        u = move_for_step(us, k)
        x = f_lin + ca.mtimes(A, x - x_lin) + ca.mtimes(B, u - u_lin)
        xs.append(x)
    r = residuals(xs, us, par, cfg, params, hm_limit_rpm)
    J = ca.jacobian(r, U)
    r0, J0 = ca.substitute([r, J], [U], [U0])
    H = ca.mtimes(J0.T, J0) + _RHO * ca.SX.eye(nv)
    g = ca.mtimes(J0.T, r0 - ca.mtimes(J0, U0))
    return ca.Function(
        "mpc_qp_data",
        [U0, P, x_lin, u_lin, rop_lin, th],
        [ca.densify(H), g],
        ["U0", "p", "x_lin", "u_lin", "rop", "theta"],
        ["h", "g"],
    )


class LinearMPC(PredictiveController):
    """Condensed linear MPC, one QP per Ts (see the module docstring)."""

    name = "mpc"

    def _build(self) -> None:
        cfg = self.cfg
        self.hs = step_lengths(cfg)
        self.nv = NU * self.c
        self.model, qp_data = _symbolic(cfg, self.sc.rig.hm_speed_limit_rpm)
        # one call per step builds the QP (linearisation, condensing, JᵀJ): the buffer API,
        # this controller's own buffers (and the QP solver's own memory: its warm start)
        self.qp_data = NzBuffer(qp_data)
        self.qp = NzBuffer(
            ca.conic(
                "mpc_qp",
                cfg.qp_solver,
                {"h": ca.Sparsity.dense(self.nv, self.nv), "a": ca.Sparsity(0, self.nv)},
                _conic_opts(cfg.qp_solver),
            )
        )
        self.lbu = np.tile(self.lo, self.c)
        self.ubu = np.tile(self.hi, self.c)
        self.qp.arg("lbx")[:] = self.lbu
        self.qp.arg("ubx")[:] = self.ubu

    def _reset_solver(self) -> None:
        self.U = None
        self.lin = None

    def linearisation(self, x: np.ndarray, u: np.ndarray, rop: float, h: float):
        """(F(x, u), A, B) of the discrete prediction model (step h s) at (x, u)."""
        xn, a, b = self.model(x, u, rop, h, param_vector(self.params))
        return np.array(xn).ravel(), np.array(a), np.array(b)

    def _solve(self, data: StepData) -> SolveResult:
        c = self.c
        if self.lin is None or self.cfg.linearise == "each_step":
            # the bend's effect is bilinear in (f, φ): linearise at the reference tool face
            # and a mid slide fraction, so that both f and φ keep their effect in A and B
            x_lin, u_lin = data.x0.copy(), data.u_prev.copy()
            x_lin[3] = data.phi_r
            u_lin[0] = 0.0
            u_lin[2] = max(u_lin[2], 0.5 * self.cfg.slide_max)
            self.lin = (x_lin, u_lin, data.rop)
        if self.U is None:
            U0 = np.tile(data.u_prev, c)
        else:  # shift the last solution by one move
            U0 = np.concatenate([self.U[NU:], self.U[-NU:]])
        U0 = np.clip(U0, self.lbu, self.ubu)
        qd, qp = self.qp_data, self.qp
        qd.args[0][:] = U0
        qd.args[1][:] = data.vector()
        qd.args[2][:] = self.lin[0]
        qd.args[3][:] = self.lin[1]
        qd.args[4][:] = self.lin[2]
        qd.args[5][:] = param_vector(self.params)
        h, g = qd()
        qp.arg("h")[:] = h
        qp.arg("g")[:] = g
        qp.arg("x0")[:] = U0
        qp()
        stats = qp.stats()
        ok = bool(stats.get("success", True))
        U = qp.out("x").copy()
        status = str(stats.get("return_status", "ok")) if not ok else "solved"
        if not ok or not np.all(np.isfinite(U)):
            return SolveResult(False, U[:NU], f"qp:{stats.get('return_status', 'failed')}")
        self.U = U
        return SolveResult(True, U[:NU].copy(), status, int(stats.get("iter_count", 0) or 0))

    def _on_failure(self) -> None:
        self.U = None
