"""Circle (constant-DLS) reference path through three targets and bent-angle sizing (SPEC §6).

Thesis §6.4.2: the 3-D circumcircle of the three targets, cut from p1 through p2 to p3, has the
constant dogleg severity DLS = 1/R; the bent sub that drills it has α = ½·k_s·DLS·(L1 + L2)
(eq. 6.30; k_s = 1.2 fixed the thesis's 3.5 cm miss, §8.1.2). Conversely DLS = 2α/(L1 + L2)
(eq. 3.4). All points in {I} (x north, y east, z down), metres; angles in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_core.planning.path import ReferencePath, angle_between

#: Collinearity measure (2·area / longest side²; equilateral ≈ 0.866) below which
#: `circle_through` raises.
COLLINEAR_TOL = 1e-6
#: Collinearity measure below which `circle_path` warns (radius ≳ 12× the span).
COLLINEAR_WARN = 1e-2
#: Start-tangent deviation (rad) beyond which `circle_path` warns.
START_TANGENT_WARN_RAD = math.radians(5.0)


@dataclass(frozen=True, eq=False)
class Circle:
    """A circle in {I}: centre (3,) m, radius m, unit normal (3,) with p1→p2→p3 counter-clockwise
    about it, and the collinearity measure 2·area/longest side² of the defining points (0 when
    collinear, √3/2 for an equilateral triangle)."""

    center: np.ndarray
    radius_m: float
    normal: np.ndarray
    collinearity: float


def circle_through(
    p1: np.ndarray, p2: np.ndarray, p3: np.ndarray, tol: float = COLLINEAR_TOL
) -> Circle:
    """3-D circumcircle of three points in {I} (m).

    Raises ValueError when the points coincide or are (nearly) collinear: collinearity measure
    |(p2 − p1) × (p3 − p1)| / longest side² (= 2·area / longest side²) below `tol`.
    """
    a_, b_, c_ = (np.asarray(p, dtype=float).reshape(3) for p in (p1, p2, p3))
    longest = max(np.linalg.norm(b_ - a_), np.linalg.norm(c_ - b_), np.linalg.norm(c_ - a_))
    if longest < 1e-12:
        raise ValueError("circle_through: the three points coincide")
    n_raw = np.cross(b_ - a_, c_ - a_)
    measure = float(np.linalg.norm(n_raw) / longest**2)
    if measure < tol:
        raise ValueError(
            f"circle_through: points are (nearly) collinear or two coincide "
            f"(collinearity {measure:.3g} < tol {tol:.3g}); no finite circle"
        )
    # circumcentre relative to p3: a = p1 − p3, b = p2 − p3
    a = a_ - c_
    b = b_ - c_
    axb = np.cross(a, b)
    axb2 = float(axb @ axb)
    center = c_ + np.cross(float(a @ a) * b - float(b @ b) * a, axb) / (2.0 * axb2)
    radius = float(np.linalg.norm(a) * np.linalg.norm(b) * np.linalg.norm(a - b)) / (
        2.0 * math.sqrt(axb2)
    )
    normal = n_raw / np.linalg.norm(n_raw)
    return Circle(center, radius, normal, measure)


def _arc_frame(
    q1: np.ndarray, q2: np.ndarray, q3: np.ndarray, tol: float
) -> tuple[Circle, np.ndarray, np.ndarray, float, float]:
    """Circle, in-plane basis (u towards p1, v = n × u = travel direction at p1), angles of p2, p3."""
    c = circle_through(q1, q2, q3, tol=tol)
    u = (q1 - c.center) / np.linalg.norm(q1 - c.center)
    v = np.cross(c.normal, u)

    def ang(q: np.ndarray) -> float:
        r = q - c.center
        return math.atan2(float(r @ v), float(r @ u)) % (2.0 * math.pi)

    return c, u, v, ang(q2), ang(q3)


def circle_path(
    p1: np.ndarray,
    p2: np.ndarray,
    p3: np.ndarray,
    samples: int = 501,
    start_tangent_i: np.ndarray | None = None,
    tol: float = COLLINEAR_TOL,
    max_dls_rad_m: float | None = None,
) -> ReferencePath:
    """The arc of the circumcircle from p1 through p2 to p3 (the arc containing p2), in {I}, m.

    start_tangent_i: the hole direction at p1 (e.g. +z for a vertical pilot); warn if the
    circle's tangent at p1 is more than 5° off it. Also warns when the points are nearly
    collinear (huge radius), when the sampled arc misses a point, and (if given) when
    DLS = 1/R exceeds `max_dls_rad_m`.
    info: radius_m, dls_rad_m (= 1/R), arc_angle_rad, center_i, normal_i, collinearity,
    start_tangent_i (the circle's), start_tangent_dev_rad (if start_tangent_i given).
    """
    if samples < 3:
        raise ValueError(f"samples must be >= 3, got {samples}")
    q1, q2, q3 = (np.asarray(p, dtype=float).reshape(3) for p in (p1, p2, p3))
    c, u, v, th2, th3 = _arc_frame(q1, q2, q3, tol)
    th = np.linspace(0.0, th3, samples)
    # put p2 exactly on the sampled arc
    j = int(np.argmin(np.abs(th - th2)))
    if 0 < j < samples - 1:
        th[j] = th2
    pts = c.center + c.radius_m * (np.cos(th)[:, None] * u + np.sin(th)[:, None] * v)
    pts[0], pts[-1] = q1, q3

    warns: list[str] = []
    info: dict = {
        "radius_m": c.radius_m,
        "dls_rad_m": 1.0 / c.radius_m,
        "arc_angle_rad": float(th3),
        "center_i": c.center.tolist(),
        "normal_i": c.normal.tolist(),
        "collinearity": c.collinearity,
        "start_tangent_i": v.tolist(),
    }
    if c.collinearity < COLLINEAR_WARN:
        warns.append(
            f"targets nearly collinear (collinearity {c.collinearity:.3g}): "
            f"radius {c.radius_m:.4g} m, DLS {1.0 / c.radius_m:.4g} rad/m"
        )
    miss = max(float(np.min(np.linalg.norm(pts - q, axis=1))) for q in (q1, q2, q3))
    if miss > 1e-6 * max(1.0, c.radius_m):
        warns.append(f"sampled circle misses a target by {miss:.3g} m")
    if start_tangent_i is not None:
        dev = angle_between(v, np.asarray(start_tangent_i, dtype=float))
        info["start_tangent_dev_rad"] = dev
        if dev > START_TANGENT_WARN_RAD:
            warns.append(
                f"circle leaves p1 {math.degrees(dev):.1f} deg off the hole direction "
                f"(> {math.degrees(START_TANGENT_WARN_RAD):.0f} deg): the path has a kink at p1"
            )
    if max_dls_rad_m is not None and 1.0 / c.radius_m > max_dls_rad_m:
        warns.append(
            f"circle DLS {1.0 / c.radius_m:.4g} rad/m exceeds the BHA's {max_dls_rad_m:.4g} rad/m"
        )
    return ReferencePath.from_points(pts, "circle", warns, info)


def circle_path_from_kickoff(
    kickoff_i: np.ndarray,
    targets_i: np.ndarray,
    samples: int = 501,
    tol: float = COLLINEAR_TOL,
    max_dls_rad_m: float | None = None,
) -> ReferencePath:
    """Kick-off → p1 in a straight line (vertical when p1 is directly below), then the circle
    p1 → p2 → p3. Exactly three targets (n, 3) in {I}, m; `samples` points in total.

    The circle's start tangent is checked against the lead-in direction (warning if > 5° off).
    info: the circle's, plus lead_in ("vertical", "straight" or "none") and lead_in_m.
    """
    k = np.asarray(kickoff_i, dtype=float).reshape(3)
    t = np.asarray(targets_i, dtype=float)
    if t.ndim != 2 or t.shape[1] != 3:
        raise ValueError(f"targets_i must have shape (3, 3), got {t.shape}")
    if len(t) != 3:
        raise ValueError(f"the circle method needs exactly 3 targets, got {len(t)}")
    p1, p2, p3 = t
    lead = p1 - k
    lead_m = float(np.linalg.norm(lead))
    if lead_m < 1e-9:
        kind, lead_dir = "none", np.array([0.0, 0.0, 1.0])
    elif math.hypot(lead[0], lead[1]) <= 1e-9 * max(1.0, lead_m) and lead[2] > 0:
        kind, lead_dir = "vertical", np.array([0.0, 0.0, 1.0])
    else:
        kind, lead_dir = "straight", lead / lead_m

    if kind == "none":
        n_arc = samples
    else:
        if samples < 5:
            raise ValueError(f"samples must be >= 5 with a lead-in, got {samples}")
        c, _, _, _, th3 = _arc_frame(p1, p2, p3, tol)
        arc_m = c.radius_m * th3
        n_lead = min(max(int(round(samples * lead_m / (lead_m + arc_m))), 2), samples - 3)
        n_arc = samples - n_lead + 1  # p1 is shared
    arc = circle_path(
        p1,
        p2,
        p3,
        samples=n_arc,
        start_tangent_i=lead_dir,
        tol=tol,
        max_dls_rad_m=max_dls_rad_m,
    )
    info = dict(arc.info)
    info.update(lead_in=kind, lead_in_m=lead_m)
    if kind == "none":
        return ReferencePath.from_points(arc.points_i, "circle", arc.warnings, info)
    line = k + np.linspace(0.0, 1.0, n_lead)[:, None] * lead
    pts = np.vstack([line[:-1], arc.points_i])
    return ReferencePath.from_points(pts, "circle", arc.warnings, info)
