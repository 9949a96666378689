"""NMPC path planner: one optimal-control solve over the whole directional section (thesis
§6.4.3, §7.2.1; SPEC §6, §12).

Model — the one model (`model.derivative`) reduced for planning, as the controllers use it
(`averaged_model.averaged_derivative`): averaged over rotate/slide cycles, with the slide
fraction f ∈ [0, slide_max] and the tool face φ as the inputs (the top drive sets φ much faster
than the hole turns, so φ is an input, not a state), WOB at its nominal value (no extra build).
The independent variable is the depth x_c of {Ic} (TVD) instead of time — the targets then sit on
grid nodes and the ROP drops out:

    d(y_c, z_c, θ, ψ, MD)/dx_c = (ẏ_c, ż_c, θ̇, ψ̇, ROP) / ẋ_c,   ẋ = derivative(x, [0, 0], f, ROP).

(the roll rate the model returns is dropped: φ is an input). Multiple shooting on a TVD grid of
about `step_m` per interval (the targets' TVDs are nodes), RK4 with two substeps, ipopt.

Objective — the sum of the horizontal misses at the targets' TVDs (the score the competition
uses; SPEC §12's floor), smoothed as √(|m|² + ε²), plus tiny terms on the slide share and the
tool-face changes that pick the smoothest of equally good plans. The returned `cost_m` is the sum
of the misses alone, in metres, comparable across bent angles (a planner can rank BHAs by it).
The problem has local minima, so it is solved from several initial guesses (tool faces towards
each target, a few slide shares) and the best is kept.

`slide_max` < 1 keeps a steering margin: the controllers need spare build to correct noise.
"""

from __future__ import annotations

import copy
import functools
import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from sim_core.averaged_model import averaged_derivative
from sim_core.config import Scenario
from sim_core.frames import control_to_inertial, inertial_to_control
from sim_core.model import ModelParams
from sim_core.planning.path import ReferencePath

_EPS_M = 2e-4  # smoothing of |miss| near 0
_W_SLIDE = 2e-4  # m of cost per metre of TVD slid
_W_DPHI = 1e-5  # m of cost per rad² of tool-face change between intervals


@dataclass
class NMPCPlan:
    """A plan: the path (in {I}), its cost and the controls that drill it."""

    path: ReferencePath
    cost_m: float  # Σ horizontal misses at the targets' TVDs
    misses_m: list[float]
    tvd_nodes_m: np.ndarray
    tool_face_rad: np.ndarray  # per interval
    slide_fraction: np.ndarray  # per interval
    solve_time_s: float
    status: str
    guesses: int
    bent_angle_deg: float
    info: dict = field(default_factory=dict)


def _grid(z0: float, target_z: list[float], step_m: float) -> tuple[np.ndarray, list[int]]:
    nodes = [z0]
    idx = []
    for z in target_z:
        n = max(1, math.ceil((z - nodes[-1]) / step_m - 1e-9))
        nodes += list(np.linspace(nodes[-1], z, n + 1)[1:])
        idx.append(len(nodes) - 1)
    return np.array(nodes), idx


def _rhs(params: ModelParams):
    """(s = [y_c, z_c, θ, ψ, md], u = [φ, f], x_c) → ds/dx_c, from the one model."""
    s = ca.SX.sym("s", 5)
    u = ca.SX.sym("u", 2)
    xc = ca.SX.sym("xc")
    x7 = ca.vertcat(xc, s[0], s[1], u[0], s[2], s[3], params.p_nom_n)
    xd = averaged_derivative(x7, ca.vertcat(0.0, 0.0, u[1]), params, 1.0)
    dx = xd[0]
    ds = ca.vertcat(xd[1], xd[2], xd[4], xd[5], 1.0) / dx
    return ca.Function("plan_rhs", [s, u, xc], [ds])


def _rk4(f, s, u, xc, h, m):
    dh = h / m
    for _ in range(m):
        k1 = f(s, u, xc)
        k2 = f(s + 0.5 * dh * k1, u, xc + 0.5 * dh)
        k3 = f(s + 0.5 * dh * k2, u, xc + 0.5 * dh)
        k4 = f(s + dh * k3, u, xc + dh)
        s = s + dh / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        xc = xc + dh
    return s


_CACHE_SIZE = 32  # plans kept (a sweep's configurations: bent angles × slide shares)


def plan(
    kickoff_i: np.ndarray,
    targets_i: np.ndarray,
    params: ModelParams,
    slide_max: float = 0.85,
    step_m: float = 0.02,
    samples: int = 501,
) -> NMPCPlan:
    """Solve the planning problem (see the module docstring) from a vertical kick-off.

    The plan depends on its arguments alone, so it is solved once per configuration in a
    process and a copy handed out after that (the runs of a sweep over seeds share it); its
    `solve_time_s` is the solve's."""
    kick = tuple(float(v) for v in np.asarray(kickoff_i, dtype=float).ravel())
    tg = tuple(float(v) for v in np.asarray(targets_i, dtype=float).ravel())
    key = (kick, tg, params, float(slide_max), float(step_m), int(samples))
    return copy.deepcopy(_cached_plan(*key))


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _cached_plan(kick, tg, params, slide_max, step_m, samples) -> NMPCPlan:
    return _solve_plan(np.array(kick), np.array(tg), params, slide_max, step_m, samples)


def _solve_plan(
    kickoff_i: np.ndarray,
    targets_i: np.ndarray,
    params: ModelParams,
    slide_max: float,
    step_m: float,
    samples: int,
) -> NMPCPlan:
    t0 = time.perf_counter()
    kick = np.asarray(kickoff_i, dtype=float)
    tg = np.asarray(targets_i, dtype=float).reshape(-1, 3)
    kick_c = inertial_to_control(kick)
    tg_c = inertial_to_control(tg)
    ahead = tg_c[:, 0] > kick_c[0] + 1e-6
    if not np.any(ahead):
        raise ValueError("no target below the kick-off")
    tg_c_use = tg_c[ahead]
    nodes, t_idx = _grid(float(kick_c[0]), list(tg_c_use[:, 0]), step_m)
    n = len(nodes) - 1
    f = _rhs(params)

    S = ca.MX.sym("S", 5, n)
    PHI = ca.MX.sym("PHI", n)
    F = ca.MX.sym("F", n)
    s0 = ca.DM([kick_c[1], kick_c[2], 0.0, 0.0, 0.0])
    # one interval as a Function, mapped over the grid
    s_sym = ca.MX.sym("s", 5)
    u_sym = ca.MX.sym("u", 2)
    xc_sym = ca.MX.sym("xc")
    h_sym = ca.MX.sym("h")
    step = ca.Function(
        "plan_step", [s_sym, u_sym, xc_sym, h_sym], [_rk4(f, s_sym, u_sym, xc_sym, h_sym, 1)]
    )
    step_map = step.map(n)
    s_prev = ca.horzcat(s0, S[:, : n - 1])
    s_next = step_map(
        s_prev, ca.horzcat(PHI, F).T, nodes[:-1].reshape(1, -1), np.diff(nodes).reshape(1, -1)
    )
    g = ca.vec(S - s_next)
    J = 0
    miss_expr = []
    for j, k in enumerate(t_idx):
        m = S[0:2, k - 1] - ca.DM(tg_c_use[j, 1:3])
        miss_expr.append(ca.norm_2(m))
        J += ca.sqrt(ca.sumsqr(m) + _EPS_M**2)
    dzs = np.diff(nodes)
    J += _W_SLIDE * ca.dot(F, ca.DM(dzs))
    J += _W_DPHI * ca.sumsqr(PHI[1:] - PHI[:-1])
    w = ca.vertcat(ca.vec(S), PHI, F)
    nlp = {"x": w, "f": J, "g": g}
    solver = ca.nlpsol(
        "nmpc_path",
        "ipopt",
        nlp,
        {
            "ipopt": {"print_level": 0, "max_iter": 300, "tol": 1e-9, "sb": "yes"},
            "print_time": False,
            "expand": True,
        },
    )
    miss_fn = ca.Function("misses", [w], [ca.vertcat(*miss_expr)])
    lbw = np.concatenate([np.full(5 * n, -np.inf), np.full(n, -4 * math.pi), np.zeros(n)])
    ubw = np.concatenate([np.full(5 * n, np.inf), np.full(n, 4 * math.pi), np.full(n, slide_max)])

    # initial guesses: tool face towards each target (near vertical the bend at roll φ points
    # along (0, sin φ, −cos φ) in {Ic}), a few slide shares
    faces = []
    for t in tg_c_use:
        dy, dz = t[1] - kick_c[1], t[2] - kick_c[2]
        if math.hypot(dy, dz) > 1e-6:
            faces.append(math.atan2(dy, -dz))
    if not faces:
        faces = [0.0]
    faces = sorted(set(round(a, 6) for a in faces + [float(np.mean(faces))]))
    best = None
    tried = 0
    for phi0 in faces:
        for f0 in (0.6 * slide_max,):
            s_guess = _simulate(step, s0, np.full(n, phi0), np.full(n, f0), nodes)
            x0 = np.concatenate([s_guess.T.ravel(), np.full(n, phi0), np.full(n, f0)])
            sol = solver(x0=x0, lbx=lbw, ubx=ubw, lbg=0.0, ubg=0.0)
            tried += 1
            obj = float(sol["f"])
            status = solver.stats().get("return_status", "")
            if best is None or obj < best[0]:
                best = (obj, np.array(sol["x"]).ravel(), status)
    obj, wopt, status = best
    phi = wopt[5 * n : 6 * n]
    fr = wopt[6 * n : 7 * n]
    misses = [float(v) for v in np.array(miss_fn(wopt)).ravel()]
    # dense path: integrate the optimal controls on a fine grid
    sub = max(1, math.ceil(samples / n))
    pts_c = [kick_c.copy()]
    s = s0
    for k in range(n):
        zs = np.linspace(nodes[k], nodes[k + 1], sub + 1)
        for a, b in zip(zs[:-1], zs[1:], strict=True):
            s = step(s, ca.DM([phi[k], fr[k]]), a, b - a)
            sv = np.array(s).ravel()
            pts_c.append(np.array([b, sv[0], sv[1]]))
    pts_i = control_to_inertial(np.array(pts_c))
    elapsed = time.perf_counter() - t0
    cost = float(sum(misses))
    bent = math.degrees(params.alpha_rad)
    info = {
        "cost_m": cost,
        "target_misses_m": misses,
        "objective": obj,
        "bent_angle_deg": bent,
        "slide_max": slide_max,
        "solve_time_s": elapsed,
        "status": status,
        "guesses": tried,
        "mean_slide_fraction": float(np.average(fr, weights=dzs)),
    }
    path = ReferencePath.from_points(pts_i, "nmpc", info=info)
    return NMPCPlan(path, cost, misses, nodes, phi, fr, elapsed, status, tried, bent, info)


def _simulate(step, s0, phi, fr, nodes) -> np.ndarray:
    s = s0
    out = []
    for k in range(len(nodes) - 1):
        s = step(s, ca.DM([phi[k], fr[k]]), nodes[k], nodes[k + 1] - nodes[k])
        out.append(np.array(s).ravel())
    return np.array(out)


def nmpc_path(
    kickoff_i: np.ndarray,
    targets_i: np.ndarray,
    samples: int = 501,
    scenario: Scenario | None = None,
    params: ModelParams | None = None,
    slide_max: float | None = None,
    step_m: float | None = None,
) -> ReferencePath:
    """PATH_BUILDERS entry: the NMPC plan's path; its cost and misses are in `path.info`."""
    if params is None:
        if scenario is None:
            raise ValueError("nmpc path needs the scenario or the model parameters")
        params = ModelParams.from_scenario(scenario)
    if scenario is not None:
        slide_max = scenario.path.nmpc_slide_max if slide_max is None else slide_max
        step_m = scenario.path.nmpc_step_m if step_m is None else step_m
    return plan(
        kickoff_i,
        targets_i,
        params,
        slide_max=0.85 if slide_max is None else slide_max,
        step_m=0.02 if step_m is None else step_m,
        samples=samples,
    ).path
