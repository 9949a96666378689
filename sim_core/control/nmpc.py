"""NMPC for directional drilling (thesis §6.5.3, §7.3.3, §8.2.3; SPEC §7).

The nonlinear prediction model of `mpc_common` (the one model, rotate/slide averaged, inputs
[ω_td, ω_hm, f]) in multiple shooting: the decision is w = [x_1 … x_N, u_0 … u_{c−1}, s_1 … s_N]
with the shooting constraints x_{k+1} = F(x_k, u_k) (RK4), the input bounds (TD within ±60 RPM)
and the WOB band as a soft constraint with slacks s_k ≥ 0:

    wob_min − s_k ≤ P_wob,k ≤ wob_max + s_k,   cost + w_wob_band·Σ s_k.

The objective is `mpc_common.residuals` (the thesis's weights, input-rate penalties, the terminal
aim/target terms). The model parameters are an input of every Function (read from the
ParamStore at each solve), so a new bent angle needs no rebuild. Solvers (`nlp_solver`):
- "sqp" (default): Gauss–Newton SQP — the Hessian JᵀJ of the residuals; an Armijo backtracking
  line search on the ℓ1 merit f + μ·‖violation‖₁; at most `max_iter` iterations per step (2 by
  default; 1 is the real-time iteration), warm-started from the last solution one
  sample time on (`_shifted_guess`: the nodes at their times + Ts, the tool face without whole
  turns in the moves or against the estimate). Each
  iteration's QP (`nmpc_qp`):
  - "condensed" (default): the state steps eliminated through the linearised shooting
    constraints, so the QP is over the moves and slacks only (NU·c + N numbers, the WOB band its
    only general constraints) and a dense active-set solver (daqp by default) solves it; the QP
    data, the condensing and the shooting multipliers come from one CasADi Function. It is the
    same QP as the sparse one (the steps agree to ~1e-10); the QP solve is about 10× cheaper
    (measured 27–67 µs against 0.26–0.5 ms), a whole SQP iteration ~1.2–1.5× (the evaluation
    of the Jacobians, ~0.2–0.4 ms in CasADi's virtual machine, dominates). The QP's data come
    from one of two paths (`mpc.nmpc_kernel`; the summary's `controller_kernel` says which
    ran): the compiled one (`nmpc_kernels`: the shooting with its sensitivities and the
    condensing compiled by numba from the one model, each QP solve certified by its KKT
    conditions; the default when numba is installed) or the pure one (that one CasADi
    Function); both compute the same numbers to rounding (tested). The compiled path solves
    each QP first by a primal–dual active-set method on the bounds alone (`_nmpc_jit.box_qp`,
    warm-started from the bounds held at the last QP; ~11 µs against daqp's ~50 µs through
    CasADi on S3), used when its solution meets the WOB band and passes the KKT certificate,
    daqp otherwise (on S3 seed 1 the box solver's optimum was certified for all 1,326 QPs,
    within 2e-10 of daqp's);
  - "sparse": the multiple-shooting QP as it is, solved by qrqp (the QP data as nonzeros), its
    active set warm-started from the last QP.
  On S3 noisy + NMPC path the SQP (condensed) scored a median of 0.0302 m over seeds 1–10
  (0.0388 m over seeds 1–5; the sparse QP 0.0359 m there, ipopt 0.0307 m at about five times
  the solve time), 0.0257 m with today's EKF at 3 iterations. That warm start shifted the
  nodes by index (the tail's nodes by `tail_step_s`, not Ts) and kept whole turns of the tool
  face the roll's unwrapping put in, which parked the plan in a local minimum (a move spinning
  a full turn; the cost twice the converged one's) and made the real-time iteration steer worse
  (0.0290 m). With the warm start above, seeds 1–10: 1 iteration 0.0260 m (seeds 1–5 0.0266),
  2 iterations 0.0238 m (the default), 3 iterations 0.0240 m; at horizon 20, 2 iterations
  0.0117 m (3 iterations with the old warm start: 0.0356 m) while the real-time iteration
  loses the plan there (0.26 m: its iterates swing the tool-face rate from bound to bound; a
  larger Levenberg term holds one horizon and loses the other: 1e-1 scored 0.020 m at 20 and
  0.048 m at 10, 1e-2 0.025 m at 10 and 0.13 m at 20);
  with the spline path 2 iterations 0.0337 m, 3 iterations 0.0335 m. See
  benchmarks/bench_mpc_speed.py for the measured times;
- "ipopt": the same NLP with ipopt (exact Hessian, MUMPS, ≤ 30 iterations), warm-started —
  the reference.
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
    scalar_index,
    split_par,
    step_lengths,
)
from sim_core.control.nmpc_kernels import CompiledMerit, CompiledSQPData, jit_kernels
from sim_core.frames import TWO_PI
from sim_core.kernels import param_vector, symbolic_params
from sim_core.model import N_STATES
from sim_core.units import RPM_TO_RAD_S

_REG = 1e-8  # Levenberg term on the GN Hessian
_SLACK_REG = 1e-4
_TOL_DEC = 1e-6  # SQP: stop when the merit's predicted decrease is below this (relative)
_TOL_VIOL = 1e-8  # … and the shooting and band constraints are met to this (ℓ1)
_ALPHA_MIN = 1e-3  # smallest line-search step
_KKT_TOL = 1e-8  # compiled path: a QP solve whose KKT conditions hold to this is certified
_CERTIFIED = {"success": True, "return_status": "certified"}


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
        th, params = symbolic_params()
        par = split_par(P, n)
        us = [U[:, j] for j in range(c)]
        xs = [X[:, k] for k in range(n)]
        w = ca.vertcat(ca.vec(X), ca.vec(U), S)
        r = residuals(xs, us, par, cfg, params, self.sc.rig.hm_speed_limit_rpm)
        self.nw = w.shape[0]
        self.ng = nx * n + 2 * n
        self.n_dyn = nx * n
        self.nz = self.nw - self.n_dyn
        self._bounds()
        compiled = cfg.nlp_solver == "sqp" and cfg.nmpc_qp == "condensed"
        kern = jit_kernels() if compiled and cfg.nmpc_kernel == "auto" else None
        if kern is not None:  # the shooting is the kernels': no symbolic RK4 needed
            self._build_compiled(kern, w, P, th, r, ca.jacobian(r, w))
            return
        self.kernel = "casadi"  # the pure path: CasADi Functions in its virtual machine
        hs = step_lengths(cfg)
        g_dyn = []
        x_prev = par["x0"]
        for k in range(n):
            u = move_for_step(us, k)
            g_dyn.append(xs[k] - rk4_step(x_prev, u, params, par["rop"], hs[k], cfg.substeps))
            x_prev = xs[k]
        wob = X[6, :].T
        g_band = ca.vertcat(wob + S, wob - S)  # ≥ wob_min, ≤ wob_max
        g = ca.vertcat(*g_dyn, g_band)
        lin_cost = cfg.w_wob_band * ca.sum1(S) + 0.5 * _SLACK_REG * ca.sumsqr(S)
        f = 0.5 * ca.sumsqr(r) + lin_cost
        if cfg.nlp_solver == "ipopt":
            self.solver = ca.nlpsol(
                "nmpc",
                "ipopt",
                {"x": w, "p": ca.vertcat(P, th), "f": f, "g": g},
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
            return
        Jr = ca.jacobian(r, w)
        H = ca.mtimes(Jr.T, Jr) + ca.hessian(lin_cost, w)[0]
        H = H + _REG * ca.SX.eye(self.nw)
        grad = ca.mtimes(Jr.T, r) + ca.gradient(lin_cost, w)
        Jg = ca.jacobian(g, w)
        self.merit_data = NzBuffer(
            ca.Function("nmpc_merit", [w, P, th], [f, g], ["w", "p", "theta"], ["f", "g"])
        )
        if cfg.nmpc_qp == "sparse":
            # one call per SQP iteration: the QP's data as nonzeros (the layout qrqp takes)
            self.sqp_data = NzBuffer(
                ca.Function(
                    "nmpc_sqp",
                    [w, P, th],
                    [H, grad, g, Jg, f],
                    ["w", "p", "theta"],
                    ["h", "grad", "g", "a", "f"],
                )
            )
            qp = ca.conic("nmpc_qp", "qrqp", {"h": H.sparsity(), "a": Jg.sparsity()}, QRQP_OPTS)
            self.qp = NzBuffer(qp)
        else:
            self._build_condensed(w, P, th, r, Jr, grad, g, Jg, f)

    def _bounds(self) -> None:
        cfg, n, c, nx = self.cfg, self.n, self.c, N_STATES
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
        self._shift = shift_matrix(step_lengths(cfg), cfg.ts_s)
        self._move_of_node = np.minimum(np.arange(n), c - 1)

    def _build_condensed(self, w, P, th, r, Jr, grad, g, Jg, f) -> None:
        """The QP with the state steps eliminated (condensed). The linearised shooting
        constraints L·dX + J_z·dz + g_dyn = 0 (L = ∂g_dyn/∂X, unit lower block-bidiagonal) give
        the state steps as an affine function of the move and slack steps, dX = T_x·dz + t_x,
        so the QP is over dz (NU·c + N numbers) with the WOB band as its only general
        constraints — the same QP as the sparse one, solved by a dense active-set solver.
        The shooting constraints' multipliers (for the merit's penalty) follow from the
        stationarity of the states' rows, Lᵀ·λ_dyn = −(H·dw + ∇f + J_bandᵀ·λ_band)_X, affine in
        (dz, λ_band): λ_dyn = M_z·dz + M_b·λ_band + m_0. All of it is one CasADi Function (SX:
        no small-matrix BLAS calls, whose threads stall on a busy machine)."""
        nd, nz, nx, n = self.n_dyn, self.nz, N_STATES, self.n
        Jdyn = Jg[:nd, :]
        blk = [Jdyn[nx * k : nx * (k + 1), nx * (k - 1) : nx * k] for k in range(1, n)]

        def forward(rhs):  # L⁻¹·rhs by blocks (∂g_k/∂x_k = I, ∂g_k/∂x_{k−1} = blk[k−1])
            out = [rhs[0:nx, :]]
            for k in range(1, n):
                out.append(rhs[nx * k : nx * (k + 1), :] - ca.mtimes(blk[k - 1], out[-1]))
            return ca.vertcat(*out)

        def backward(rhs):  # L⁻ᵀ·rhs
            out = [rhs[nx * (n - 1) :, :]]
            for k in range(n - 2, -1, -1):
                out.insert(0, rhs[nx * k : nx * (k + 1), :] - ca.mtimes(blk[k].T, out[0]))
            return ca.vertcat(*out)

        tt = -forward(ca.horzcat(Jdyn[:, nd:], g[:nd]))
        tx, t0 = tt[:, :nz], tt[:, nz]
        jr_x = Jr[:, :nd]
        jr_z = ca.mtimes(jr_x, tx) + Jr[:, nd:]
        r_t = ca.mtimes(jr_x, t0)
        s0 = NU * self.c
        slack = ca.diag(ca.vertcat(ca.DM.zeros(s0), _SLACK_REG * ca.DM.ones(nz - s0)))
        hc = ca.mtimes(jr_z.T, jr_z) + _REG * (ca.mtimes(tx.T, tx) + ca.DM.eye(nz)) + slack
        gc = ca.mtimes(jr_z.T, r_t) + _REG * ca.mtimes(tx.T, t0)
        gc = gc + ca.mtimes(tx.T, grad[:nd]) + grad[nd:]
        jb = Jg[nd:, :]
        jb_x = jb[:, :nd]
        ac = ca.mtimes(jb_x, tx) + jb[:, nd:]
        band0 = g[nd:] + ca.mtimes(jb_x, t0)
        jrx_t = jr_x.T
        m_z = -backward(ca.mtimes(jrx_t, jr_z) + _REG * tx)
        m_b = -backward(jb_x.T)
        m_0 = -backward(ca.mtimes(jrx_t, r_t) + _REG * t0 + grad[:nd])
        outs = {
            "h": hc,
            "g_qp": gc,
            "a": ac,
            "band0": band0,
            "tx": tx,
            "t0": t0,
            "grad": grad,
            "g": g,
            "f": f,
            "m_z": m_z,
            "m_b": m_b,
            "m_0": m_0,
        }
        fn = ca.Function(
            "nmpc_sqp_condensed",
            [w, P, th],
            [ca.densify(v) for v in outs.values()],
            ["w", "p", "theta"],
            list(outs),
        )
        self.sqp_data = NzBuffer(fn)
        sd = self.sqp_data
        self._views = {
            k: sd.out(k).reshape(fn.size_out(k), order="F") for k in ("tx", "m_z", "m_b")
        }
        self._build_dense_qp()

    def _build_compiled(self, kern, w, P, th, r, Jr) -> None:
        """The condensed QP's data and the merit through the compiled kernels
        (`nmpc_kernels`): the same numbers as `_build_condensed`'s Function (tested), the
        shooting and the condensing compiled, the residuals a small CasADi Function."""
        cfg = self.cfg
        layout = {
            "n": self.n,
            "c": self.c,
            "hs": step_lengths(cfg),
            "substeps": cfg.substeps,
            "rop_index": scalar_index("rop", self.n),
            "w_band": cfg.w_wob_band,
            "reg": _REG,
            "slack_reg": _SLACK_REG,
        }
        names = ["w", "p", "theta"]
        res = ca.Function("nmpc_residuals", [w, P, th], [r, Jr], names, ["r", "jr"])
        bounds = (self.lbw, self.ubw, self.lbg, self.ubg)
        self.sqp_data = CompiledSQPData(kern, res, layout, bounds)
        self.merit_data = CompiledMerit(
            kern, ca.Function("nmpc_r", [w, P, th], [r], names, ["r"]), layout, bounds
        )
        self._views = self.sqp_data.views
        self.kernel = "numba"
        self._kern = kern
        self._build_dense_qp()
        self.sqp_data.bind_qp(self.qp)
        self._dw = np.zeros(self.nw)
        qp, nz, nb = self.qp, self.nz, 2 * self.n
        kkt = (
            qp.arg("h").reshape(nz, nz), qp.arg("g"), qp.arg("a").reshape(nz, nb),
            qp.out("x"), qp.out("lam_a"), qp.out("lam_x"),
            qp.arg("lba"), qp.arg("uba"), qp.arg("lbx"), qp.arg("ubx"), _KKT_TOL,
        )  # fmt: skip
        self._certify = lambda: kern.qp_optimal(*kkt)
        self._bounds_held = np.zeros(nz, dtype=np.int8)  # the box QP's warm start
        box = (*kkt[:3], *kkt[6:10], self._bounds_held, *kkt[3:6])
        self._box_qp = lambda: kern.box_qp(*box)

    def _build_dense_qp(self) -> None:
        """The condensed QP's solver (dense: NU·c + N unknowns, the 2·N band rows)."""
        nz, n = self.nz, self.n
        solver = self.cfg.nmpc_qp_solver
        self.qp = NzBuffer(
            ca.conic(
                "nmpc_qp",
                solver,
                {"h": ca.Sparsity.dense(nz, nz), "a": ca.Sparsity.dense(2 * n, nz)},
                _dense_qp_opts(solver),
            )
        )

    def _certify(self) -> bool:
        """Whether the last QP solve is certified optimal without the solver's statistics
        (the compiled path checks its KKT conditions; the pure path asks the solver)."""
        return False

    def _reset_solver(self) -> None:
        self.w = None
        if self.kernel == "numba":
            self._bounds_held[:] = 0
        self.lam_g = None
        self.lam_x = None

    def _on_failure(self) -> None:
        self.w = None

    def _initial_guess(self, data: StepData) -> np.ndarray:
        """The SQP's start within the bounds: the last solution shifted (`_shifted_guess`; on
        the compiled path its kernel), or the moves held from the estimate."""
        n, c = self.n, self.c
        if self.w is not None and self.kernel == "numba":
            w = np.empty(self.nw)
            rad = RPM_TO_RAD_S * self.cfg.ts_s
            self._kern.shifted_guess(
                self.w, self._shift, n, c, float(data.x0[3]), rad, self.lbw, self.ubw, w
            )
            return w
        if self.w is not None:
            return np.clip(self._shifted_guess(float(data.x0[3])), self.lbw, self.ubw)
        u = np.clip(data.u_prev, self.lo, self.hi)
        u = np.array([0.0, u[1], u[2]])
        X = []
        x = data.x0.copy()
        for h in step_lengths(self.cfg):
            x = np.array(rk4_step(x, u, self.params, data.rop, h, self.cfg.substeps), dtype=float)
            X.append(x)
        w = np.concatenate([np.ravel(X), np.tile(u, c), np.zeros(n)])
        return np.clip(w, self.lbw, self.ubw)

    def _shifted_guess(self, phi0: float) -> np.ndarray:
        """The last solution one sample time on, for the solve at tool face phi0 (rad): its
        states and slacks at each node's time + Ts (`shift_matrix`: the tail's nodes are
        `tail_step_s` apart, so an index shift would move them by that), its moves one on with
        the last one holding the tool face (as the tail does), no whole turns of the tool face
        in the moves (a turn costs tool-face error and gains nothing: the bend's direction is
        periodic) and the tool faces moved by the whole turns between the estimate's roll and
        the last prediction of it (the roll is unwrapped near the estimate)."""
        n, c, nx, iu = self.n, self.c, N_STATES, self.iu
        w_old = self.w
        X = self._shift @ w_old[: nx * n].reshape(n, nx)
        S = self._shift @ w_old[iu + NU * c :]
        U = w_old[iu : iu + NU * c].reshape(c, NU)
        U = np.vstack([U[1:], U[-1:]])
        U[-1, 0] = 0.0
        rad = RPM_TO_RAD_S * self.cfg.ts_s  # tool face turned by one move of 1 RPM
        turns = np.round(U[:, 0] * (rad / TWO_PI))
        U[:, 0] -= turns * (TWO_PI / rad)
        X[:, 3] -= TWO_PI * np.cumsum(turns)[self._move_of_node]
        X[:, 3] += TWO_PI * round((phi0 - float(w_old[3])) / TWO_PI)
        return np.concatenate([X.ravel(), U.ravel(), S])

    def _sqp(self, w: np.ndarray, p: np.ndarray):
        """Gauss–Newton SQP from w: each QP (sparse or condensed), an Armijo backtracking line
        search on the ℓ1 merit f + μ·‖constraint violation‖₁ (μ above the largest multiplier),
        until the predicted decrease is below `_TOL_DEC` with the constraints met, or
        `max_iter`."""
        qp_step, merit = self._prepare(p)
        mu = 0.0
        status, iters = "max_iter", 0
        for it in range(self.cfg.max_iter):
            step = qp_step(w)
            iters = it + 1
            if isinstance(step, str):
                return SolveResult(False, np.zeros(NU), f"qp:{step}", iters)
            dw, gdw, viol0, f0, lam_max = step
            mu = max(mu, 1.1 * lam_max)
            dec = gdw - mu * viol0  # directional derivative of the merit
            if -dec <= _TOL_DEC * (1.0 + abs(f0)) and viol0 <= _TOL_VIOL:
                status = "solved"
                break
            phi0 = f0 + mu * viol0
            alpha = 1.0
            while True:
                wt = w + alpha * dw
                if merit(wt, mu) <= phi0 + 1e-4 * alpha * dec or alpha < _ALPHA_MIN:
                    break
                alpha *= 0.5
            w = wt
        return w, status, iters

    def _prepare(self, p: np.ndarray):
        """Set the solve's parameters p (`StepData.vector`) and the model's; returns the path's
        QP step, w → (dw, ∇f·dw, ‖violation of g‖₁, f, max |λ|) or the failed QP's status,
        and its merit, (w, μ) → f + μ·‖violation of g‖₁, both at w."""
        th = param_vector(self.params)
        if self.kernel == "numba":
            self.sqp_data.set_params(p, th)
            self.merit_data.set_params(p, th)
            return self._qp_step_compiled, self.merit_data.phi
        for buf in (self.sqp_data, self.merit_data):
            buf.arg("p")[:] = p
            buf.arg("theta")[:] = th
        sparse = self.cfg.nmpc_qp == "sparse"
        return (self._qp_step_sparse if sparse else self._qp_step_condensed), self._merit

    def _merit(self, w: np.ndarray, mu: float) -> float:
        """The ℓ1 merit f(w) + μ·‖constraint violation at w‖₁ (the pure path)."""
        md = self.merit_data
        md.arg("w")[:] = w
        ft, gt = md()
        return float(ft[0]) + mu * _violation(gt, self.lbg, self.ubg)

    def _solve_qp(self) -> dict:
        """Solve the QP warm-started from the last one's active set (retry from an empty one);
        returns its stats."""
        qp = self.qp
        qp()
        st = _CERTIFIED if self._certify() else qp.stats()
        if not st.get("success", False):
            qp.arg("lam_a0")[:] = 0.0
            qp.arg("lam_x0")[:] = 0.0
            qp()
            st = qp.stats()
        qp.arg("lam_a0")[:] = qp.out("lam_a")
        qp.arg("lam_x0")[:] = qp.out("lam_x")
        return st

    def _qp_step_sparse(self, w: np.ndarray):
        """(dw, ∇f·dw, ‖violation of g‖₁, f, max |λ_g|) of the sparse multiple-shooting QP at
        w, or its status."""
        sd, qp = self.sqp_data, self.qp
        sd.arg("w")[:] = w
        h, grad, gv, a, fv = sd()
        qp.arg("h")[:] = h
        qp.arg("g")[:] = grad
        qp.arg("a")[:] = a
        qp.arg("lba")[:] = self.lbg - gv
        qp.arg("uba")[:] = self.ubg - gv
        qp.arg("lbx")[:] = self.lbw - w
        qp.arg("ubx")[:] = self.ubw - w
        st = self._solve_qp()
        if not st.get("success", False):
            return str(st.get("return_status", ""))
        lam = qp.out("lam_a")
        dw = qp.out("x").copy()
        lam_max = float(np.max(np.abs(lam), initial=0.0))
        return dw, float(grad @ dw), _violation(gv, self.lbg, self.ubg), float(fv[0]), lam_max

    def _qp_step_condensed(self, w: np.ndarray):
        """(dw, ∇f·dw, ‖violation of g‖₁, f, max |λ_g|) of the condensed QP at w (see
        `_build_condensed`), or its status."""
        sd, qp, nd, iu = self.sqp_data, self.qp, self.n_dyn, self.iu
        sd.arg("w")[:] = w
        hc, gc, ac, band0, _, t0, grad, gv, fv, _, _, m0 = sd()
        qp.arg("h")[:] = hc
        qp.arg("g")[:] = gc
        qp.arg("a")[:] = ac
        qp.arg("lba")[:] = self.lbg[nd:] - band0
        qp.arg("uba")[:] = self.ubg[nd:] - band0
        qp.arg("lbx")[:] = self.lbw[iu:] - w[iu:]
        qp.arg("ubx")[:] = self.ubw[iu:] - w[iu:]
        st = self._solve_qp()
        if not st.get("success", False):
            return str(st.get("return_status", ""))
        v = self._views
        dz = qp.out("x")
        lam_band = qp.out("lam_a")
        dw = np.concatenate([v["tx"].dot(dz) + t0, dz])
        lam_dyn = v["m_z"].dot(dz) + v["m_b"].dot(lam_band) + m0
        lam_max = max(float(np.max(np.abs(lam_dyn))), float(np.max(np.abs(lam_band))))
        return dw, float(grad @ dw), _violation(gv, self.lbg, self.ubg), float(fv[0]), lam_max

    def _qp_step_compiled(self, w: np.ndarray):
        """`_qp_step_condensed` through the compiled kernels: the QP's data written into the
        QP's inputs in one kernel call, the step and the multipliers in another."""
        f0 = self.sqp_data.qp_data(w)
        qp = self.qp
        if self._box_qp() and self._certify():  # else the dense solver (daqp) solves it
            st = _CERTIFIED
            qp.arg("lam_a0")[:] = qp.out("lam_a")
            qp.arg("lam_x0")[:] = qp.out("lam_x")
        else:
            st = self._solve_qp()
            self._bounds_held[:] = np.sign(qp.out("lam_x"))
        if not st.get("success", False):
            return str(st.get("return_status", ""))
        dw = self._dw
        lam_max, gdw, viol0 = self.sqp_data.step(qp.out("x"), qp.out("lam_a"), dw)
        return dw, gdw, viol0, f0, lam_max

    def _solve(self, data: StepData) -> SolveResult:
        p = data.vector()
        w = self._initial_guess(data)
        if self.cfg.nlp_solver == "ipopt":
            args = {
                "x0": w,
                "p": np.concatenate([p, param_vector(self.params)]),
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


def shift_matrix(hs: list[float], ts: float) -> np.ndarray:
    """(n, n) M: M·X is the node trajectory X (node k at t_k = h_1 + … + h_k, s) at the times
    t_k + ts, linear between the nodes, continued along the last interval beyond the last node
    (held when there is one node)."""
    t = np.cumsum(hs)
    n = len(t)
    m = np.zeros((n, n))
    for k, tq in enumerate(t + ts):
        if n == 1:
            m[k, 0] = 1.0
            continue
        j = min(int(np.searchsorted(t, tq, side="right")), n - 1)  # t[j-1] <= tq < t[j]
        j = max(j, 1)
        a = (tq - t[j - 1]) / (t[j] - t[j - 1])
        m[k, j - 1] = 1.0 - a
        m[k, j] = a
    return m


def _dense_qp_opts(solver: str) -> dict:
    if solver == "qpoases":
        return {"printLevel": "none", "sparse": False, "error_on_fail": False}
    if solver == "daqp":
        return {"error_on_fail": False}
    return QRQP_OPTS


def _violation(gv: np.ndarray, lbg: np.ndarray, ubg: np.ndarray) -> float:
    return float(np.sum(np.maximum(lbg - gv, 0.0)) + np.sum(np.maximum(gv - ubg, 0.0)))
