"""The scenario's reference path from the kick-off (SPEC §6); a circle may set the bent angle."""

from __future__ import annotations

import math

import numpy as np

from sim_core.config import Scenario, ScenarioError, drillstring_limits
from sim_core.model import ModelParams
from sim_core.planning import PATH_BUILDERS, ReferencePath, bent_angle_for_dls
from sim_core.planning.bending import with_bending_warnings


def build_reference(sc: Scenario, params: ModelParams) -> tuple[ReferencePath, ModelParams]:
    """The reference path from the pilot bottom through the targets, and the model parameters
    (another bent angle when the circle method sets it from the circle's DLS × k_s)."""
    method = sc.path.method
    if method not in PATH_BUILDERS:
        raise ScenarioError(
            f"path.method: '{method}' is not available (have: {', '.join(sorted(PATH_BUILDERS))})"
        )
    kickoff = np.array([0.0, 0.0, sc.operation.pilot_depth_m])
    targets = np.asarray(sc.targets, dtype=float)
    kw: dict = {"samples": sc.path.samples}
    if method == "spline":
        kw["vertical_start"] = sc.path.vertical_start
    if method not in ("spline", "circle"):
        kw["scenario"] = sc
        kw["params"] = params
    try:
        path = PATH_BUILDERS[method](kickoff, targets, **kw)
    except ValueError as exc:
        raise ScenarioError(f"path.method {method}: {exc}") from None
    if method == "circle" and sc.path.set_bent_angle_from_circle:
        alpha = bent_angle_for_dls(path.info["dls_rad_m"], sc.bha.l1_m, sc.bha.l2_m, sc.path.k_s)
        params = ModelParams.from_scenario(sc, bent_angle_deg=math.degrees(alpha))
    course = sc.drillstring.curvature_course_m
    path = with_bending_warnings(path, drillstring_limits(sc), params.dls_rad_m, course)
    return path, params
