"""NMPC for directional drilling (thesis §6.5.3, §7.3.3, §8.2.3; SPEC §7).

The nonlinear prediction model of `mpc_common` (the one model, rotate/slide averaged, inputs
[ω_td, ω_hm, f]) in multiple shooting: the decision is w = [x_1 … x_N, u_0 … u_{c−1}, s_1 … s_N]
with the shooting constraints x_{k+1} = F(x_k, u_k) (RK4), the input bounds (TD within ±60 RPM)
and the WOB band as a soft constraint with slacks s_k ≥ 0:

    wob_min − s_k ≤ P_wob,k ≤ wob_max + s_k,   cost + w_wob_band·Σ s_k.

The objective is `mpc_common.residuals` (the thesis's weights, input-rate penalties, the terminal
aim/target terms). Solvers (`nlp_solver`):
- "sqp" (default): Gauss–Newton SQP — the Hessian JᵀJ of the residuals; the QP data (Hessian,
  gradient, constraints and their Jacobian, as nonzeros) from one CasADi Function per iteration
  and the QP solved by qrqp on the sparse multiple-shooting structure, both through the buffer
  API; the QP's active set warm-started from the last QP; an Armijo backtracking line search on
  the ℓ1 merit f + μ·‖violation‖₁; at most `max_iter` iterations per step (3 by default; 1 is the
  real-time iteration), warm-started from the last solution shifted. On S3 noisy + NMPC path,
  seeds 1–5, it scored a median of 0.0359 m against ipopt's 0.0307 m (seed 1 alike, 0.0305 vs
  0.0303; seeds 2 and 4 worse) at about a fifth of the solve time; full-step RTI (max_iter 1)
  steered worse still (0.044–0.049 m on seed 1);
- "ipopt": the same NLP with ipopt (exact Hessian, MUMPS, ≤ 30 iterations), warm-started —
  the reference (see benchmarks/bench_mpc_speed.py for the measured times).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from sim_core.averaged_model import rk4_step
from sim_core.control.mpc_common import (
    NU,
    QRQP_OPTS,
    NzBuffer,
    PredictiveController,
    SolveResult,
    StepData,
    move_for_step,
    n_par,
    residuals,
    split_par,
    step_lengths,
)
from sim_core.model import N_STATES
from sim_core.units import RPM_TO_RAD_S

_REG = 1e-8  # Levenberg term on the GN Hessian
_SLACK_REG = 1e-4
_TOL_DEC = 1e-6  # SQP: stop when the merit's predicted decrease is below this (relative)
_TOL_VIOL = 1e-8  # … and the shooting and band constraints are met to this (ℓ1)
_ALPHA_MIN = 1e-3  # smallest line-search step


class NMPC(PredictiveController):
    """Multiple-shooting NMPC (see the module docstring)."""

    name = "nmpc"

    def _build(self) -> None:
        cfg, n, c = self.cfg, self.n, self.c
        nx = N_STATES
        X = ca.SX.sym("X", nx, n)
        U = ca.SX.sym("U", NU, c)
        S = ca.SX.sym("S", n)
        P = ca.SX.sym("p", n_par(n))
        par = split_par(P, n)
        us = [U[:, j] for j in range(c)]
        xs = [X[:, k] for k in range(n)]
        hs = step_lengths(cfg)
        g_dyn = []
        x_prev = par["x0"]
        for k in range(n):
            u = move_for_step(us, k)
            g_dyn.append(xs[k] - rk4_step(x_prev, u, self.params, par["rop"], hs[k], cfg.substeps))
            x_prev = xs[k]
        wob = X[6, :].T
        g_band = ca.vertcat(wob + S, wob - S)  # ≥ wob_min, ≤ wob_max
        g = ca.vertcat(*g_dyn, g_band)
        w = ca.vertcat(ca.vec(X), ca.vec(U), S)
        r = residuals(xs, us, par, cfg, self.params, self.sc)
        lin_cost = cfg.w_wob_band * ca.sum1(S) + 0.5 * _SLACK_REG * ca.sumsqr(S)
        self.nw = w.shape[0]
        self.ng = g.shape[0]
        self.n_dyn = nx * n
        # bounds
        lbw = np.full(self.nw, -np.inf)
        ubw = np.full(self.nw, np.inf)
        iu = nx * n
        for j in range(c):
            lbw[iu + NU * j : iu + NU * (j + 1)] = self.lo
            ubw[iu + NU * j : iu + NU * (j + 1)] = self.hi
        lbw[iu + NU * c :] = 0.0
        self.lbw, self.ubw = lbw, ubw
        self.lbg = np.concatenate(
            [np.zeros(self.n_dyn), np.full(n, cfg.wob_min_n), np.full(n, -np.inf)]
        )
        self.ubg = np.concatenate(
            [np.zeros(self.n_dyn), np.full(n, np.inf), np.full(n, cfg.wob_max_n)]
        )
        self.iu = iu
        if cfg.nlp_solver == "ipopt":
            f = 0.5 * ca.sumsqr(r) + lin_cost
            self.solver = ca.nlpsol(
                "nmpc",
                "ipopt",
                {"x": w, "p": P, "f": f, "g": g},
                {
                    "ipopt": {
                        "print_level": 0,
                        "max_iter": 30,
                        "tol": 1e-6,
                        "acceptable_tol": 1e-4,
                        "acceptable_iter": 3,
                        "warm_start_init_point": "yes",
                        "mu_init": 1e-4,
                    },
                    "print_time": False,
                    "expand": True,
                },
            )
        else:
            f = 0.5 * ca.sumsqr(r) + lin_cost
            Jr = ca.jacobian(r, w)
            H = ca.mtimes(Jr.T, Jr) + ca.hessian(lin_cost, w)[0]
            H = H + _REG * ca.SX.eye(self.nw)
            grad = ca.mtimes(Jr.T, r) + ca.gradient(lin_cost, w)
            Jg = ca.jacobian(g, w)
            # one call per SQP iteration: the QP's data as nonzeros (the layout qrqp takes)
            self.sqp_data = NzBuffer(
                ca.Function(
                    "nmpc_sqp",
                    [w, P],
                    [H, grad, g, Jg, f],
                    ["w", "p"],
                    ["h", "grad", "g", "a", "f"],
                )
            )
            self.merit_data = NzBuffer(
                ca.Function("nmpc_merit", [w, P], [f, g], ["w", "p"], ["f", "g"])
            )
            qp = ca.conic("nmpc_qp", "qrqp", {"h": H.sparsity(), "a": Jg.sparsity()}, QRQP_OPTS)
            self.qp = NzBuffer(qp)

    def _reset_solver(self) -> None:
        self.w = None
        self.lam_g = None
        self.lam_x = None

    def _on_failure(self) -> None:
        self.w = None

    def _initial_guess(self, data: StepData) -> np.ndarray:
        n, c, nx = self.n, self.c, N_STATES
        if self.w is not None:  # shift: x_k ← x_{k+1}, u_j ← u_{j+1}
            w = self.w.copy()
            X = w[: nx * n].reshape(n, nx)
            U = w[self.iu : self.iu + NU * c].reshape(c, NU)
            X = np.vstack([X[1:], X[-1:]])
            U = np.vstack([U[1:], U[-1:]])
            S = w[self.iu + NU * c :]
            return np.concatenate([X.ravel(), U.ravel(), np.concatenate([S[1:], S[-1:]])])
        u = np.clip(data.u_prev, self.lo, self.hi)
        u = np.array([0.0, u[1], u[2]])
        X = []
        x = data.x0.copy()
        for h in step_lengths(self.cfg):
            x = np.array(rk4_step(x, u, self.params, data.rop, h, self.cfg.substeps), dtype=float)
            X.append(x)
        return np.concatenate([np.ravel(X), np.tile(u, c), np.zeros(n)])

    def _sqp(self, w: np.ndarray, p: np.ndarray):
        """Gauss–Newton SQP from w: each QP solved by qrqp, an Armijo backtracking line search
        on the ℓ1 merit f + μ·‖constraint violation‖₁ (μ above the largest multiplier), until
        the predicted decrease is below `_TOL_DEC` with the constraints met, or `max_iter`."""
        sd, md, qp = self.sqp_data, self.merit_data, self.qp
        sd.arg("p")[:] = p
        md.arg("p")[:] = p
        qh, qg, qa = qp.arg("h"), qp.arg("g"), qp.arg("a")
        qlba, quba, qlbx, qubx = qp.arg("lba"), qp.arg("uba"), qp.arg("lbx"), qp.arg("ubx")
        qx, qlam_a, qlam_x = qp.out("x"), qp.out("lam_a"), qp.out("lam_x")
        # the QP's active set carries over from the last QP (iteration or solve)
        qp.arg("lam_a0")[:] = qlam_a
        qp.arg("lam_x0")[:] = qlam_x
        lbg, ubg = self.lbg, self.ubg
        mu = 0.0
        status, iters = "max_iter", 0
        for it in range(self.cfg.max_iter):
            sd.arg("w")[:] = w
            h, grad, gv, a, fv = sd()
            f0 = float(fv[0])
            qh[:] = h
            qg[:] = grad
            qa[:] = a
            qlba[:] = lbg - gv
            quba[:] = ubg - gv
            qlbx[:] = self.lbw - w
            qubx[:] = self.ubw - w
            qp()
            if not qp.stats().get("success", False):  # retry from an empty active set
                qp.arg("lam_a0")[:] = 0.0
                qp.arg("lam_x0")[:] = 0.0
                qp()
            qp.arg("lam_a0")[:] = qlam_a
            qp.arg("lam_x0")[:] = qlam_x
            iters = it + 1
            st = qp.stats()
            if not st.get("success", False):
                return SolveResult(False, np.zeros(NU), f"qp:{st.get('return_status', '')}", iters)
            dw = qx.copy()
            viol0 = _violation(gv, lbg, ubg)
            mu = max(mu, 1.1 * float(np.max(np.abs(qlam_a), initial=0.0)))
            dec = float(grad @ dw) - mu * viol0  # directional derivative of the merit
            if -dec <= _TOL_DEC * (1.0 + abs(f0)) and viol0 <= _TOL_VIOL:
                status = "solved"
                break
            phi0 = f0 + mu * viol0
            alpha = 1.0
            while True:
                wt = w + alpha * dw
                md.arg("w")[:] = wt
                ft, gt = md()
                phit = float(ft[0]) + mu * _violation(gt, lbg, ubg)
                if phit <= phi0 + 1e-4 * alpha * dec or alpha < _ALPHA_MIN:
                    break
                alpha *= 0.5
            w = wt
        return w, status, iters

    def _solve(self, data: StepData) -> SolveResult:
        p = data.vector()
        w = self._initial_guess(data)
        w = np.clip(w, self.lbw, self.ubw)
        if self.cfg.nlp_solver == "ipopt":
            args = {
                "x0": w,
                "p": p,
                "lbx": self.lbw,
                "ubx": self.ubw,
                "lbg": self.lbg,
                "ubg": self.ubg,
            }
            if self.lam_g is not None:
                args["lam_g0"] = self.lam_g
                args["lam_x0"] = self.lam_x
            sol = self.solver(**args)
            st = self.solver.stats()
            ok = bool(st.get("success", False))
            w = np.array(sol["x"]).ravel()
            self.lam_g = np.array(sol["lam_g"]).ravel()
            self.lam_x = np.array(sol["lam_x"]).ravel()
            status = str(st.get("return_status", ""))
            iters = int(st.get("iter_count", 0))
            if not ok and status not in (
                "Maximum_Iterations_Exceeded",
                "Solved_To_Acceptable_Level",
            ):
                return SolveResult(False, data.u_prev, f"ipopt:{status}", iters)
            status = "solved" if ok else status
        else:
            res = self._sqp(w, p)
            if isinstance(res, SolveResult):
                return res
            w, status, iters = res
        if not np.all(np.isfinite(w)):
            return SolveResult(False, data.u_prev, "non_finite", iters)
        self.w = w
        u0 = w[self.iu : self.iu + NU].copy()
        phi_next = float(data.x0[3] + RPM_TO_RAD_S * u0[0] * self.cfg.ts_s)
        if not math.isfinite(phi_next):
            phi_next = None
        return SolveResult(True, u0, status, iters, phi_next)


def _violation(gv: np.ndarray, lbg: np.ndarray, ubg: np.ndarray) -> float:
    return float(np.sum(np.maximum(lbg - gv, 0.0)) + np.sum(np.maximum(gv - ubg, 0.0)))
