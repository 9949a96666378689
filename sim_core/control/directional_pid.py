"""Directional PID (thesis §6.5.2, §7.3.4): a tool-face PID on φ_r plus the WOB PID.

Steering beyond the thesis ("duty_cycle", the default): a bent motor builds at its full DLS
whenever it slides and drills straight when it rotates, so to drill a smaller curvature it must
mix the two (SPEC §12). Each tick the controller takes the single constant-curvature arc from
the estimated bit (position, hole direction) through the aim point (guidance.arc_to_target):
its curvature κ and bend direction give the tool face φ_r and the sliding share
f = clip(κ / DLS_BHA, 0, 1). Over every `slide_cycle_m` of measured depth the bit slides for
the first f of the cycle (tool face held on φ_r) and rotates for the rest (TD at `rotate_rpm`);
a rotating part ends only once the tool face comes round to φ_r, so sliding starts on target.
"thesis" steering slides all the time (f = 1), as the thesis did.

Aim point: the tracker's lookahead point on the path; with `target_aim`, the next target itself
once it is nearer than twice the lookahead (so the last metres go for the target, not the line).
"""

from __future__ import annotations

import numpy as np

from sim_core.config import Scenario
from sim_core.control.base import ControlContext, ControlOutput
from sim_core.control.simple import SimpleOperations
from sim_core.estimation import Estimate
from sim_core.frames import TWO_PI, inertial_to_control
from sim_core.guidance import arc_to_target
from sim_core.model import ModelParams, ParamStore, as_store
from sim_core.planning.angle_reference import tool_face_reference
from sim_core.plant import Command


def steering_demand(
    bit_i: np.ndarray, tangent_i: np.ndarray, aim_i: np.ndarray | None, est: Estimate
) -> tuple[float, float | None]:
    """(curvature needed rad/m, tool face φ_r or None) for the arc from the bit (position and
    hole direction in {I}) through the aim point."""
    if aim_i is None:
        return 0.0, None
    arc = arc_to_target(bit_i, tangent_i, aim_i)
    if arc.along_m <= 0.0 or not arc.bend_dir_i.any():
        return 0.0, None
    # the thesis's angle reference (eq. 6.34–6.36), pointed along the arc's bend direction
    phi, theta, psi = est.x[3], est.x[4], est.x[5]
    n_c = inertial_to_control(arc.bend_dir_i)
    return arc.dls_rad_m, tool_face_reference(phi, theta, psi, np.zeros(3), n_c)


class DirectionalPID:
    """Tool-face PID + WOB PID with rotate/slide mixing."""

    name = "pid"

    def __init__(self, sc: Scenario, params: ParamStore | ModelParams, simple: SimpleOperations):
        self.sc = sc
        self.store = as_store(params)
        self.simple = simple
        self.cfg = sc.controller
        self.reset()

    @property
    def params(self) -> ModelParams:
        """The model parameters now (read from the twin's one store)."""
        return self.store.params

    def reset(self) -> None:
        self.cycle_start_md: float | None = None
        self.rotating = False

    def step(self, ctx: ControlContext) -> ControlOutput:
        if ctx.entered:
            self.simple.reset()
            self.reset()
        cfg = self.cfg
        dls_req, phi_r = ctx.dls_required_rad_m, ctx.phi_ref
        # a float: the array element's number, with scalar arithmetic's cost rather than numpy's
        phi = float(ctx.est.x[3])
        f = 1.0 if cfg.steering == "thesis" else min(1.0, dls_req / self.store.params.dls_rad_m)
        if phi_r is None:  # nothing to build towards: hold the tool face, rotate
            phi_r = phi
            f = 0.0 if cfg.steering != "thesis" else 1.0

        md = ctx.est.md_m
        if self.cycle_start_md is None or md - self.cycle_start_md >= cfg.slide_cycle_m:
            self.cycle_start_md = md
        frac = (md - self.cycle_start_md) / cfg.slide_cycle_m
        want_slide = frac < f

        if want_slide and self.rotating:
            # finish the turn: hand over to the position loop once φ_r is just ahead
            ahead = (phi_r - phi) % TWO_PI
            if ahead < 1.0 or ahead > TWO_PI - 0.05:
                self.rotating = False
                self.simple.orient.reset()
        elif not want_slide:
            self.rotating = True

        if self.rotating:
            td = cfg.rotate_rpm
            sliding = False
        else:
            td = self.simple.orient.step(phi_r, phi, ctx.dt_s)
            sliding = True
        hm = self.simple.hold_wob(ctx, self.sc.operation.wob_ref_n)
        return ControlOutput(
            Command(td, hm, True),
            slide_fraction=f,
            sliding=sliding,
            dls_required_rad_m=dls_req,
            status="rotate" if self.rotating else "slide",
        )
