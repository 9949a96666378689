"""The one model (`model.derivative`) averaged over rotate/slide cycles, for prediction and
planning (the linear MPC, the NMPC and the NMPC path planner share it).

A bent motor builds at its DLS towards the tool face only while it slides; rotating averages the
bend out (SPEC §2). Over a cycle in which a share f of the drilled depth is slid, the mean body
pitch rate is f·DLS·ROP and the mean bit direction is the BHA axis turned by f·α towards the tool
face:

    ẋ = derivative(x, [ω_td, ω_hm], params with DLS → f·DLS, α → f·α, k_b → f·k_b, ROP)

with u = [ω_td, ω_hm, f]. f = 1 is the thesis's model exactly.
"""

from __future__ import annotations

import dataclasses

from sim_core.model import ModelParams, derivative


def averaged_derivative(x, u, params: ModelParams, rop_m_s):
    """ẋ of the rotate/slide-averaged model: `model.derivative` with f·DLS, f·α, f·k_b.

    x: the 7 states; u: [ω_td, ω_hm, f]. Works for the back ends `model.derivative` takes.
    """
    f = u[2]
    pf = dataclasses.replace(
        params,
        dls_rad_m=f * params.dls_rad_m,
        alpha_rad=f * params.alpha_rad,
        wob_build_k=f * params.wob_build_k,
    )
    return derivative(x, [u[0], u[1]], pf, rop_m_s)


def rk4_step(x, u, params: ModelParams, rop_m_s, ts: float, substeps: int):
    """x after Ts of the averaged model, RK4 with `substeps` steps (CasADi or numpy)."""
    h = ts / substeps
    for _ in range(substeps):
        k1 = averaged_derivative(x, u, params, rop_m_s)
        k2 = averaged_derivative(x + 0.5 * h * k1, u, params, rop_m_s)
        k3 = averaged_derivative(x + 0.5 * h * k2, u, params, rop_m_s)
        k4 = averaged_derivative(x + h * k3, u, params, rop_m_s)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x
