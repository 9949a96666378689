"""Drill-pipe bending in planning (SPEC §11; thesis §3.4.3): a reference path, or a BHA, that
bends the pipe tighter than its minimum radius of curvature gets a path warning.

The path's curvature is measured as the drilled hole would show it: the angle between the
tangents at the two ends of a course of arc length (as two survey stations a course apart see
it; the minimum-curvature method's dogleg over the course length), not the turning of single
dense samples, where the joint of two pieces shows as a spike.
Frame {I} (x north, y east, z down), metres; curvature in rad/m.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sim_core.mechanics import DrillStringLimits
from sim_core.planning.path import ReferencePath


def max_course_curvature(path: ReferencePath, course_m: float) -> tuple[float, float]:
    """Largest dogleg / course length over any course of ≥ `course_m` of the path (rad/m), and
    the arc length s (m) where that course starts. (0, 0) for a path shorter than one course."""
    p, s = path.points_i, path.s_m
    d = np.diff(p, axis=0)
    t = d / np.linalg.norm(d, axis=1)[:, None]  # unit tangent of each segment, from s[i]
    starts = s[:-1]
    j = np.searchsorted(starts, starts + course_m, side="left")
    ok = j < len(starts)
    if not ok.any():
        return 0.0, 0.0
    i = np.nonzero(ok)[0]
    j = j[ok]
    cos = np.clip(np.einsum("ij,ij->i", t[i], t[j]), -1.0, 1.0)
    kappa = np.arccos(cos) / (starts[j] - starts[i])
    k = int(np.argmax(kappa))
    return float(kappa[k]), float(starts[i[k]])


def bending_warnings(
    path: ReferencePath,
    limits: DrillStringLimits,
    bha_dls_rad_m: float,
    course_m: float,
) -> list[str]:
    """Warnings for a path or a BHA (its sliding DLS, rad/m) bending the pipe below
    `limits.min_radius_safe_m`."""
    out: list[str] = []
    r_min = limits.min_radius_safe_m
    pipe = (
        f"the drill pipe's minimum {r_min:.2f} m ({limits.material.name}; "
        f"elastic limit {limits.min_radius_elastic_m:.2f} m)"
    )
    kappa, s = max_course_curvature(path, course_m)
    if kappa > limits.max_dls_rad_m:
        z = float(path.point_at(s)[2])
        out.append(
            f"reference path bends to a radius of {1.0 / kappa:.2f} m "
            f"({math.degrees(kappa):.0f} °/m over {course_m * 100:.1f} cm at TVD {z:.3f} m), "
            f"below {pipe}"
        )
    if bha_dls_rad_m > limits.max_dls_rad_m:
        out.append(
            f"BHA DLS {math.degrees(bha_dls_rad_m):.1f} °/m drills a radius of "
            f"{1.0 / bha_dls_rad_m:.2f} m, below {pipe}"
        )
    return out


def with_bending_warnings(
    path: ReferencePath, limits: DrillStringLimits, bha_dls_rad_m: float, course_m: float
) -> ReferencePath:
    """The same path with `bending_warnings` added to its warnings."""
    extra = bending_warnings(path, limits, bha_dls_rad_m, course_m)
    if not extra:
        return path
    return dataclasses.replace(path, warnings=(*path.warnings, *extra))
