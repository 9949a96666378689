"""The continuous model of the rig, written once (SPEC §2; thesis §6.2, eq. 6.11–6.26).

State  x = [x_c, y_c, z_c, φ, θ, ψ, P_wob]: bit position in {Ic} (m), BHA roll/pitch/yaw of the
           body in {Ic} (rad), weight on bit (N).
Input  u = [ω_td, ω_hm]: top-drive speed and hoisting-motor speed (RPM).

    body rate      ω_b = [2π/60·ω_td,  DLS·ROP + β_wob,  0]
    Euler rates    [φ̇, θ̇, ψ̇] = E(φ, θ)·ω_b                      (frames.euler_rates, eq. 6.14)
    bit velocity   ṗ_c = Rz(ψ)·Ry(θ)·Rx(φ)·Ry(α)·[ROP, 0, 0]     (frames.bit_direction_ic, 6.16)
    hoisting motor ṗ_hm = k_hm·ω_hm,  k_hm = lead/(60·π·d_bs)
    load cell      Ṗ_wob = K_wc·(k_hm·ω_hm − ROP)  (in contact; the plant resolves contact with
                   the algebraic form P_wob = max(0, K_wc·(p_hm − l_drilled)), `load_cell_wob`)
    extra build    β_wob = k_b·clip(P_wob − P_nom, 0, ΔP_max)·ROP  (thesis Fig. 6.2)

ROP is not a state (thesis §6.2.4): it is a parameter of each call, set by the ROP logic of the
plant or, in the estimator and the controllers, by the measured/estimated ROP.

`derivative` evaluates for Python floats (math; fastest in the one-run loop), numpy arrays of
shape (7, N) (vectorised batches of runs) and CasADi SX/MX symbols (Jacobians, MPC, NMPC).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim_core.backend import backend_for
from sim_core.config import Scenario
from sim_core.frames import bit_direction_ic, euler_rates
from sim_core.units import RPM_TO_RAD_S

N_STATES = 7
STATE_NAMES = ("x_c", "y_c", "z_c", "phi", "theta", "psi", "wob")


@dataclass(frozen=True)
class ModelParams:
    """Parameters of the continuous model, all SI except motor speeds (RPM)."""

    alpha_rad: float  # bent-sub angle α
    dls_rad_m: float  # build rate when sliding, 2α/(L1+L2)
    k_hm_m_s_per_rpm: float  # hoisting motor: metres per second per RPM
    k_wc_n_m: float  # load-cell spring constant K_wc
    wob_build_k: float  # k_b, rad/m of extra build per N above P_nom
    p_nom_n: float
    dp_max_n: float
    rop_m_s: float  # default ROP used when a call does not pass one

    @classmethod
    def from_scenario(cls, sc: Scenario, bent_angle_deg: float | None = None) -> ModelParams:
        """Build the parameters from a scenario (optionally with another bent angle)."""
        bha = sc.bha
        alpha = math.radians(bha.bent_angle_deg if bent_angle_deg is None else bent_angle_deg)
        dls = dls_for_bent_angle(alpha, bha.l1_m, bha.l2_m)
        return cls(
            alpha_rad=alpha,
            dls_rad_m=dls,
            k_hm_m_s_per_rpm=hoist_gain(sc.rig.hm_lead_m, sc.rig.hm_screw_diameter_m),
            k_wc_n_m=sc.rig.k_wc_n_m,
            wob_build_k=bha.wob_build_fraction * dls / bha.wob_build_span_n,
            p_nom_n=bha.p_nom_n,
            dp_max_n=bha.wob_build_span_n,
            rop_m_s=sc.rop.nominal_m_s,
        )


class ParamStore:
    """The twin's model parameters, held once.

    Every part of a twin (plant, sensors, estimator, controllers, survey taker, guidance) keeps a
    reference to the one store and reads `store.params` where it uses them, so a bent-sub change
    (`set`) reaches all of them at once and no part can keep an old α. `version` counts the
    changes: a part that caches something derived from the parameters keys the cache by it.
    CasADi functions take the numbers as inputs rather than baking them in, so a change never
    rebuilds a function on the session thread.
    """

    def __init__(self, params: ModelParams):
        self._params = params
        self.version = 0

    @property
    def params(self) -> ModelParams:
        return self._params

    def set(self, params: ModelParams) -> None:
        self._params = params
        self.version += 1


def as_store(params: ParamStore | ModelParams) -> ParamStore:
    """The store itself, or a new store holding `params` (a part built on its own)."""
    return params if isinstance(params, ParamStore) else ParamStore(params)


def bent_angle_for_dls(dls_rad_m: float, l1_m: float, l2_m: float, k_s: float = 1.0) -> float:
    """Bent angle α (rad) that drills `dls_rad_m` (rad/m): α = ½·k_s·DLS·(L1 + L2) (eq. 6.30).

    l1_m: bit to bend, l2_m: bend to the first stabiliser contact (m); k_s: empirical scale
    (thesis §8.1.2: 1.2).
    """
    _check_lengths(l1_m, l2_m)
    return 0.5 * k_s * dls_rad_m * (l1_m + l2_m)


def dls_for_bent_angle(alpha_rad: float, l1_m: float, l2_m: float) -> float:
    """DLS (rad/m) a bent angle `alpha_rad` builds: 2α/(L1 + L2) (eq. 3.4).

    α = 5.1°, L1 = 0.15 m, L2 = 0.085 m → 0.7575 rad/m (43.4 °/m).
    """
    _check_lengths(l1_m, l2_m)
    return 2.0 * alpha_rad / (l1_m + l2_m)


def _check_lengths(l1_m: float, l2_m: float) -> None:
    if not (l1_m >= 0 and l2_m >= 0 and l1_m + l2_m > 0):
        raise ValueError(f"need L1, L2 >= 0 with L1 + L2 > 0, got L1={l1_m}, L2={l2_m}")


def hoist_gain(lead_m: float, screw_diameter_m: float) -> float:
    """k_hm = lead/(60·π·d_bs): hoisting speed (m/s) per motor RPM (thesis eq. 6.26)."""
    return lead_m / (60.0 * math.pi * screw_diameter_m)


def hoist_speed_m_s(hm_rpm, params: ModelParams):
    """Hoisting-motor linear speed (m/s, positive down) for a motor speed in RPM."""
    return params.k_hm_m_s_per_rpm * hm_rpm


def load_cell_wob(p_hm_m: float, l_drilled_m: float, params: ModelParams) -> float:
    """Load cell as a spring (thesis eq. 6.17): P_wob = max(0, K_wc·(p_hm − l_drilled)), N."""
    return max(0.0, params.k_wc_n_m * (p_hm_m - l_drilled_m))


def wob_extra_build(wob_n, rop_m_s, params: ModelParams, ops):
    """β_wob: linear, saturated extra pitch rate above nominal WOB (rad/s)."""
    excess = ops.fmin(ops.fmax(wob_n - params.p_nom_n, 0.0), params.dp_max_n)
    return params.wob_build_k * excess * rop_m_s


def derivative(x, u, params: ModelParams, rop_m_s=None):
    """ẋ = f(x, u) for the 7-state model (SPEC §2).

    x: [x_c, y_c, z_c, φ, θ, ψ, P_wob] (m, rad, N); u: [ω_td, ω_hm] (RPM);
    rop_m_s: rate of penetration (m/s), defaults to params.rop_m_s. Works for sequences or
    arrays of floats, numpy arrays with a trailing batch dimension (shape (7, N)) and CasADi
    symbols; returns a numpy array or a CasADi column of the same kind.
    """
    rop = params.rop_m_s if rop_m_s is None else rop_m_s
    ops = backend_for(x, u, rop)
    phi, theta, psi, wob = x[3], x[4], x[5], x[6]
    td_rpm, hm_rpm = u[0], u[1]

    p = RPM_TO_RAD_S * td_rpm
    q = params.dls_rad_m * rop + wob_extra_build(wob, rop, params, ops)
    phi_dot, theta_dot, psi_dot = euler_rates(phi, theta, p, q, 0.0, ops)
    dx, dy, dz = bit_direction_ic(phi, theta, psi, params.alpha_rad, ops)
    wob_dot = params.k_wc_n_m * (hoist_speed_m_s(hm_rpm, params) - rop)
    return ops.stack([rop * dx, rop * dy, rop * dz, phi_dot, theta_dot, psi_dot, wob_dot])
