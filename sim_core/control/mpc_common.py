"""What the linear MPC and the NMPC share: the prediction model, the objective, the step logic.

Design (thesis §6.5.3, §7.3.2–7.3.3; SPEC §7; beyond the thesis as noted):

Prediction model — the one model (`model.derivative`) averaged over a rotate/slide cycle
(`averaged_model`).
A bent motor builds at its DLS towards the tool face only while it slides; rotating averages the
bend out (SPEC §2). Over a cycle in which a share f of the drilled depth is slid, the mean body
pitch rate is f·DLS·ROP and the mean bit direction is the BHA axis turned by f·α towards the tool
face. So the controllers predict with

    ẋ = derivative(x, [ω_td, ω_hm], params with DLS → f·DLS, α → f·α, k_b → f·k_b, ROP)

where the inputs are u = [ω_td, ω_hm, f]: the tool-face rate while sliding (TD RPM, ±td_limit),
the hoisting-motor speed (RPM) and the slide fraction f ∈ [0, slide_max]. The roll φ is the tool
face the next slide uses. f = 1 is the thesis's model exactly. RK4 with `substeps` per Ts.

Objective (least squares, each term a scaled error times √weight; §8.2.2 weights by default):
- stage k = 1…N: position error to the path point at the predicted progress (closest point plus
  the distance drilled by step k), (x_c, y_c, z_c) in {Ic} / position_scale; θ, ψ to the path
  tangent (weights 0 by default); WOB − WOB_ref / wob_scale; over the control horizon also the
  tool face φ − φ_r and — beyond the thesis — the slide share f against the share the arc to the
  aim point needs with this BHA, f_ref = DLS_req/DLS (the rotate-versus-slide knowledge);
- the prediction grid: Ts over the control horizon, then `tail_step_s` steps (tool face, slide
  share and HM held), so a 10-step horizon sees ~9 cm of hole — the build of a bent motor acts
  over tens of centimetres, a 10 s horizon (1 cm) cannot see it;
- input rates over the control horizon;
- beyond the thesis — terminal terms that make the horizon see the targets, not just the line:
  "aim": the lateral miss, at the aim point (the path lookahead, or the next target once near),
  of the predicted hole direction at the end of the horizon; "target": how far the next target
  lies outside the reach of the BHA from the predicted terminal state,
      shortfall = max(0, |d⊥| − ½·margin·DLS·|d|²)   (guidance arc, SPEC §9),
  so the controller keeps the next target reachable with the DLS it has.

Step logic (both controllers): a solve every Ts (1 s = every 10 ticks at dt = 0.1 s) gives the
tool face φ_cmd (the predicted φ after one step), the slide fraction f and the HM speed; between
solves a 10 Hz inner loop realises them — the directional PID's tool-face position loop and its
rotate/slide duty cycle (`DirectionalPID` with φ_r := φ_cmd, DLS_req := f·DLS), and the HM held
at the solved speed. A failed solve, an injected failure or a solve over `time_budget_s` (when set) hands
that Ts to the directional PID with its own references; each such step counts one fallback.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from sim_core.averaged_model import rk4_step
from sim_core.config import MPCConfig, Scenario
from sim_core.control.base import ControlContext, ControlOutput
from sim_core.control.directional_pid import DirectionalPID
from sim_core.control.simple import SimpleOperations
from sim_core.frames import bit_direction_ic, inertial_to_control, unwrap_near
from sim_core.kernels import symbolic_params
from sim_core.model import N_STATES, ModelParams, ParamStore, as_store
from sim_core.plant import Command
from sim_core.units import RPM_TO_RAD_S

NU = 3  # [ω_td (RPM), ω_hm (RPM), slide fraction]


# ----------------------------------------------------------------------------- prediction model
def discrete_model(substeps: int) -> ca.Function:
    """CasADi Function F(x, u, rop, h, theta) → (x⁺, ∂x⁺/∂x, ∂x⁺/∂u): a step of length h (s)
    and its linearisation; theta = `param_vector(params)`."""
    x = ca.SX.sym("x", N_STATES)
    u = ca.SX.sym("u", NU)
    rop = ca.SX.sym("rop")
    h = ca.SX.sym("h")
    th, params = symbolic_params()
    xn = rk4_step(x, u, params, rop, h, substeps)
    return ca.Function(
        "discrete_model",
        [x, u, rop, h, th],
        [xn, ca.jacobian(xn, x), ca.jacobian(xn, u)],
        ["x", "u", "rop", "h", "theta"],
        ["xn", "A", "B"],
    )


def step_lengths(cfg: MPCConfig) -> list[float]:
    """Prediction step lengths (s): Ts over the control horizon, `tail_step_s` after it."""
    c = min(cfg.control_horizon, cfg.prediction_horizon)
    return [cfg.ts_s if k < c else cfg.tail_step_s for k in range(cfg.prediction_horizon)]


def move_for_step(us: list, k: int):
    """The input applied over prediction step k: move k inside the control horizon; after it the
    last move with the tool face held (ω_td = 0)."""
    c = len(us)
    if k < c:
        return us[k]
    last = us[-1]
    return ca.vertcat(0.0, last[1], last[2]) if isinstance(last, (ca.SX, ca.MX)) else last


# ----------------------------------------------------------------------------- objective
_SCALARS = ("phi_r", "theta_r", "psi_r", "wob_ref", "aim_dist", "target_on", "rop", "f_ref")


def n_par(n: int) -> int:
    """Length of the parameter vector of one solve for prediction horizon n."""
    return 7 + 3 + 3 * n + 3 + 3 + len(_SCALARS)


def scalar_index(name: str, n: int) -> int:
    """Index of the scalar `name` (one of `_SCALARS`) in the parameter vector (horizon n)."""
    return n_par(n) - len(_SCALARS) + _SCALARS.index(name)


@dataclass
class StepData:
    """The numbers one solve needs, in {Ic} (m, rad, N, RPM)."""

    x0: np.ndarray  # (7,) estimate; φ = the tool face of the next slide
    u_prev: np.ndarray  # (3,) last move
    refs: np.ndarray  # (N, 3) path points at the predicted progress of each step
    aim: np.ndarray  # (3,) aim point
    target: np.ndarray  # (3,) next target (or the aim when none is left)
    phi_r: float
    theta_r: float
    psi_r: float
    wob_ref: float
    aim_dist_m: float  # from the end of the horizon to the aim point
    target_on: float
    rop: float
    f_ref: float  # slide share the arc to the aim point needs: DLS_req / DLS

    def vector(self) -> np.ndarray:
        return np.concatenate(
            [
                self.x0,
                self.u_prev,
                self.refs.ravel(),
                self.aim,
                self.target,
                [getattr(self, k if k != "aim_dist" else "aim_dist_m") for k in _SCALARS],
            ]
        )


def split_par(p, n: int) -> dict:
    """The symbolic parameter vector → named parts (same layout as `StepData.vector`)."""
    out = {"x0": p[0:7], "u_prev": p[7:10]}
    i = 10
    out["refs"] = [p[i + 3 * k : i + 3 * k + 3] for k in range(n)]
    i += 3 * n
    out["aim"] = p[i : i + 3]
    out["target"] = p[i + 3 : i + 6]
    i += 6
    for name in _SCALARS:
        out[name] = p[i]
        i += 1
    return out


def _smooth_pos(v, eps: float):
    return 0.5 * (v + ca.sqrt(v * v + eps * eps))


def residuals(
    xs: list, us: list, par: dict, cfg: MPCConfig, params: ModelParams, hm_limit_rpm: float
):
    """Least-squares residual vector of the objective for states x_1…x_N and moves u_0…u_{c−1}.

    xs: N predicted states (CasADi columns), us: c moves; `params` may hold symbols
    (`symbolic_params`); `hm_limit_rpm` the rig's hoisting-motor speed limit (it scales the HM
    move). Nothing else of the scenario enters (the MPC's built functions are cached on that).
    See the module docstring.
    """
    ell = cfg.position_scale_m
    res = []
    sw = {k: math.sqrt(getattr(cfg, k)) for k in ("w_x", "w_y", "w_z", "w_phi", "w_wob")}
    hs = step_lengths(cfg)
    for k, xk in enumerate(xs):
        ref = par["refs"][k]
        # stage weights per second of prediction, so the longer tail steps count for their length
        g = math.sqrt(hs[k] / cfg.ts_s)
        res += [
            g * sw["w_x"] * (xk[0] - ref[0]) / ell,
            g * sw["w_y"] * (xk[1] - ref[1]) / ell,
            g * sw["w_z"] * (xk[2] - ref[2]) / ell,
            g * sw["w_wob"] * (xk[6] - par["wob_ref"]) / cfg.wob_scale_n,
        ]
        if k < len(us):  # the tool face and the slide share matter while the controller moves
            res.append(sw["w_phi"] * (xk[3] - par["phi_r"]))
            res.append(math.sqrt(cfg.w_slide) * (us[k][2] - par["f_ref"]))
        if cfg.w_theta > 0:
            res.append(g * math.sqrt(cfg.w_theta) * (xk[4] - par["theta_r"]))
        if cfg.w_psi > 0:
            res.append(g * math.sqrt(cfg.w_psi) * (xk[5] - par["psi_r"]))
    scale = [cfg.td_limit_rpm, max(hm_limit_rpm, 1e-9), 1.0]
    rw = [math.sqrt(cfg.r_td), math.sqrt(cfg.r_hm), math.sqrt(cfg.r_slide)]
    prev = par["u_prev"]
    for uk in us:
        for i in range(NU):
            res.append(rw[i] * (uk[i] - prev[i]) / scale[i])
        prev = uk
    # terminal: where the hole goes after the horizon, continued as the constant-curvature arc
    # it drills at the end (direction d, curvature f·DLS towards the tool face, b), against the
    # aim point; and whether the next target is still within the BHA's reach
    xn, un = xs[-1], us[-1]
    d = ca.vertcat(*bit_direction_ic(xn[3], xn[4], xn[5], un[2] * params.alpha_rad, ca))
    b = ca.vertcat(*bit_direction_ic(xn[3], xn[4], xn[5], 0.5 * math.pi, ca))
    if cfg.w_aim > 0:
        L = par["aim_dist"]
        p_cont = xn[0:3] + d * L + 0.5 * un[2] * params.dls_rad_m * L * L * b
        e = par["aim"] - p_cont
        miss = e - ca.dot(e, d) * d
        res += [math.sqrt(cfg.w_aim) * miss[i] / ell for i in range(3)]
    if cfg.w_target > 0:
        e = par["target"] - xn[0:3]
        across = ca.sqrt(ca.sumsqr(e - ca.dot(e, d) * d) + 1e-12)
        reach = 0.5 * cfg.target_reach_margin * params.dls_rad_m * ca.sumsqr(e)
        short = _smooth_pos(across - reach, 1e-4)
        res.append(math.sqrt(cfg.w_target) * par["target_on"] * short / ell)
    return ca.vertcat(*res)


def input_bounds(cfg: MPCConfig, sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Per-move bounds on [ω_td, ω_hm, f]."""
    hm = sc.rig.hm_speed_limit_rpm
    return (
        np.array([-cfg.td_limit_rpm, -hm, 0.0]),
        np.array([cfg.td_limit_rpm, hm, cfg.slide_max]),
    )


# ----------------------------------------------------------------------------- fast calls
class NzBuffer:
    """Evaluate a CasADi Function through its buffer API, inputs and outputs as nonzeros.

    Like `backend.BufferedFunction` (~1 µs per call instead of ~50 µs) but sparse inputs and
    outputs keep CasADi's nonzero layout, so a QP solver can be fed the nonzeros another
    Function computed. `args[i]` / `res[i]` are the preallocated arrays (overwritten per call).
    """

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self.args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._buf, self._call = fn.buffer()
        for i, a in enumerate(self.args):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self.res):
            self._buf.set_res(i, memoryview(r))
        self._in = {k: self.args[i] for i, k in enumerate(fn.name_in())}
        self._out = {k: self.res[i] for i, k in enumerate(fn.name_out())}

    def arg(self, name: str) -> np.ndarray:
        return self._in[name]

    def out(self, name: str) -> np.ndarray:
        return self._out[name]

    def __call__(self) -> list[np.ndarray]:
        self._call()
        return self.res

    def stats(self) -> dict:
        return self._buf.stats()


QRQP_OPTS = {
    "print_iter": False,
    "print_header": False,
    "print_info": False,
    "error_on_fail": False,
}


# ----------------------------------------------------------------------------- solve result
@dataclass
class SolveResult:
    ok: bool
    u0: np.ndarray  # first move [ω_td, ω_hm, f]
    status: str
    iterations: int = 0
    phi_next: float | None = None  # predicted tool face after one step


# ----------------------------------------------------------------------------- the controller
class PredictiveController:
    """Shared step logic of the MPC and the NMPC (see the module docstring).

    Subclasses build their solver in `_build()` (once: the model parameters are an input of
    its functions, read from the store at every solve) and solve in `_solve(data)`.
    """

    name = "predictive"
    kernel = "casadi"  # the solver path (the NMPC may take its compiled one: "numba")

    def __init__(self, sc: Scenario, store: ParamStore | ModelParams, simple: SimpleOperations):
        self.sc = sc
        self.store = as_store(store)
        self.cfg: MPCConfig = sc.controller.mpc
        self.simple = simple
        self.inner = DirectionalPID(sc, self.store, simple)
        self.lo, self.hi = input_bounds(self.cfg, sc)
        self.c = min(self.cfg.control_horizon, self.cfg.prediction_horizon)
        self.n = self.cfg.prediction_horizon
        self._t_nodes = np.cumsum(step_lengths(self.cfg))  # node times of the prediction, s
        self._i2c = inertial_to_control(np.eye(3))  # p_i @ this = p_c for rows p_i
        self._build()
        self.fail_pending_s: float | None = None
        self.reset()

    @property
    def params(self) -> ModelParams:
        """The model parameters now (read from the twin's one store)."""
        return self.store.params

    # -- interface

    def reset(self) -> None:
        self.inner.reset()
        self.next_solve_t = -math.inf
        self.fail_until = -math.inf
        self.plan: SolveResult | None = None
        self.fallback_step = False
        self.fallback_reason = ""
        self.u_prev = np.array([0.0, 0.0, 0.0])
        self.phi_cmd: float | None = None
        self.solve_times: list[float] = []
        self.statuses: dict[str, int] = {}
        self._reset_solver()

    def inject_failure(self, duration_s: float) -> None:
        """Make every solve in the next `duration_s` of simulated time fail (a test of the fallback)."""
        self.fail_pending_s = float(duration_s)

    def step(self, ctx: ControlContext) -> ControlOutput:
        if ctx.entered:
            self.simple.reset()
            self.reset()
        if self.fail_pending_s is not None:
            self.fail_until = ctx.t_s + self.fail_pending_s
            self.fail_pending_s = None
        solve_tick = ctx.t_s >= self.next_solve_t - 1e-9
        solve_time = 0.0
        if solve_tick:
            self.next_solve_t = ctx.t_s + self.cfg.ts_s
            solve_time = self._new_plan(ctx)
        if self.fallback_step:
            out = self.inner.step(ctx)
            out.fallback = solve_tick
            out.status = f"fallback:{self.fallback_reason}"
            out.solve_time_s = solve_time
            return out
        plan = self.plan
        assert plan is not None
        phi = float(ctx.est.x[3])
        phi_cmd = unwrap_near(self.phi_cmd, phi)
        ctx2 = object.__new__(ControlContext)  # a shallow copy (copy.copy, at a third the cost)
        ctx2.__dict__.update(ctx.__dict__)
        ctx2.entered = False
        ctx2.phi_ref = phi_cmd
        ctx2.dls_required_rad_m = float(plan.u0[2]) * self.params.dls_rad_m
        out = self.inner.step(ctx2)
        if self.cfg.wob_control == "mpc":
            out.command = Command(out.command.td_rpm, float(plan.u0[1]), out.command.motor_on)
        out.dls_required_rad_m = ctx.dls_required_rad_m
        out.solve_time_s = solve_time
        out.status = plan.status if solve_tick else "hold"
        return out

    # -- one solve
    def _new_plan(self, ctx: ControlContext) -> float:
        data = self.step_data(ctx)
        t0 = time.perf_counter()
        try:
            res = self._solve(data)
        except Exception as exc:  # a solver crash is a failed solve: fall back, keep drilling
            res = SolveResult(False, self.u_prev.copy(), f"error:{type(exc).__name__}")
        dt = time.perf_counter() - t0
        self.solve_times.append(dt)
        status = res.status
        if ctx.t_s < self.fail_until:
            res = SolveResult(False, res.u0, "injected_failure")
        elif res.ok and self.cfg.time_budget_s is not None and dt > self.cfg.time_budget_s:
            res = SolveResult(False, res.u0, "over_time_budget")
        elif res.ok and not np.all(np.isfinite(res.u0)):
            res = SolveResult(False, res.u0, "non_finite")
        key = status if res.ok else res.status
        self.statuses[key] = self.statuses.get(key, 0) + 1
        if not res.ok:
            self.fallback_step = True
            self.fallback_reason = res.status
            self._on_failure()
            return dt
        u0 = np.clip(res.u0, self.lo, self.hi)
        res.u0 = u0
        self.fallback_step = False
        self.plan = res
        phi0 = float(data.x0[3])
        # a Python float: the inner PID unwraps it every tick, and round() of a numpy float
        # costs ~20 times more
        self.phi_cmd = float(
            res.phi_next
            if res.phi_next is not None
            else phi0 + RPM_TO_RAD_S * u0[0] * self.cfg.ts_s
        )
        self.u_prev = u0.copy()
        return dt

    def step_data(self, ctx: ControlContext) -> StepData:
        """The solve's numbers from the estimate, the tracker and the targets (all to {Ic})."""
        est = ctx.est
        x0 = np.concatenate([est.x[0:6], [est.wob_n]])
        # the tool face the model carries is the one the next slide uses: while the inner loop
        # rotates, that is the last commanded tool face, not the spinning roll
        if self.phi_cmd is not None and self.inner.rotating:
            x0[3] = unwrap_near(self.phi_cmd, float(est.x[3]))
        rop = self.params.rop_m_s
        if est.rop_m_s > 0.3 * rop:
            rop = min(est.rop_m_s, 2.0 * rop)
        dist = self._t_nodes * rop
        if ctx.track is not None and ctx.path is not None:
            tr = ctx.track
            t_ref = inertial_to_control(tr.tangent_i)
            s_nodes = tr.s_closest + dist
            refs = ctx.path.points_at(s_nodes) @ self._i2c  # (k, 3) {I} → {Ic}
            # beyond the end the path continues along its last tangent
            over = s_nodes - ctx.path.length_m
            if over[-1] > 0.0:
                end_t = inertial_to_control(ctx.path.tangent_at(ctx.path.length_m))
                refs += np.maximum(over, 0.0)[:, None] * end_t[None, :]
            aim_i = ctx.aim_i if ctx.aim_i is not None else tr.ref_i
        else:
            t_ref = inertial_to_control(ctx.tangent_i)
            refs = x0[0:3][None, :] + dist[:, None] * t_ref[None, :]
            aim_i = ctx.aim_i if ctx.aim_i is not None else ctx.bit_i + 0.03 * ctx.tangent_i
        aim = inertial_to_control(aim_i)
        # distance from the end of the horizon to the aim point, along the hole
        aim_dist = max(float(np.linalg.norm(aim - x0[0:3])) - float(dist[-1]), 1e-3)
        phi_r = float(x0[3]) if ctx.phi_ref is None else unwrap_near(ctx.phi_ref, float(x0[3]))
        theta_r = -math.asin(max(-1.0, min(1.0, float(t_ref[2]))))
        psi_r = math.atan2(float(t_ref[1]), float(t_ref[0]))
        if ctx.next_target < len(ctx.targets_i):
            target = inertial_to_control(ctx.targets_i[ctx.next_target])
            on = 1.0
        else:
            target, on = aim.copy(), 0.0
        return StepData(
            x0=x0,
            u_prev=self.u_prev.copy(),
            refs=refs,
            aim=aim,
            target=target,
            phi_r=phi_r,
            theta_r=theta_r,
            psi_r=psi_r,
            wob_ref=self.sc.operation.wob_ref_n,
            aim_dist_m=aim_dist,
            target_on=on,
            rop=rop,
            f_ref=min(self.cfg.slide_max, ctx.dls_required_rad_m / self.params.dls_rad_m),
        )

    # -- subclass hooks
    def _build(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _reset_solver(self) -> None:
        pass

    def _on_failure(self) -> None:
        pass

    def _solve(self, data: StepData) -> SolveResult:  # pragma: no cover - abstract
        raise NotImplementedError

    def stats(self) -> dict:
        """Solve-time median/p95 (s) and status counts of the solves so far."""
        t = np.array(self.solve_times) if self.solve_times else np.zeros(1)
        return {
            "solves": len(self.solve_times),
            "solve_time_median_s": float(np.median(t)),
            "solve_time_p95_s": float(np.percentile(t, 95)),
            "statuses": dict(self.statuses),
        }
