"""Cubic-spline reference path through the kick-off point and the targets (thesis §6.4.1; SPEC §6).

Each {I} coordinate (m) is a cubic spline of one parameter u, the cumulative chord length between
the given points. End conditions: natural at both ends (the thesis), or — the default — the start
tangent clamped to +z (straight down, tangent to the vertical pilot hole) and natural at the end.
"""

from __future__ import annotations

import numpy as np

from sim_core.planning.path import ReferencePath

_CURV_OVERSAMPLE = 4


def spline_path(
    kickoff_i: np.ndarray,
    targets_i: np.ndarray,
    samples: int = 501,
    vertical_start: bool = True,
    max_dls_rad_m: float | None = None,
) -> ReferencePath:
    """Cubic spline from `kickoff_i` (3,) through `targets_i` (n, 3), all in {I}, m.

    samples: number of path samples (≥ 2); the given points are always among them.
    vertical_start: clamp the start tangent to +z {I} (else natural end conditions at both ends).
    max_dls_rad_m: if given, warn when the spline's curvature exceeds it (e.g. the BHA's DLS).
    info: "max_curvature_rad_m" (analytic, from the spline's derivatives), "knots_u_m".
    """
    k = np.asarray(kickoff_i, dtype=float).reshape(3)
    t = np.asarray(targets_i, dtype=float).reshape(-1, 3)
    if len(t) == 0:
        raise ValueError("spline_path needs at least one target")
    if samples < 2:
        raise ValueError(f"samples must be >= 2, got {samples}")
    pts = np.vstack([k, t])
    chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if np.any(chords < 1e-9):
        i = int(np.argmin(chords))
        raise ValueError(f"consecutive points {i} and {i + 1} coincide (kick-off is point 0)")
    u = np.concatenate([[0.0], np.cumsum(chords)])
    if vertical_start:
        # d r/du = unit vector down at u = 0 (u ≈ arc length), second derivative 0 at the end.
        bc: object = ((1, np.array([0.0, 0.0, 1.0])), (2, np.zeros(3)))
    else:
        bc = "natural"
    from scipy.interpolate import CubicSpline  # a slow import (~0.4 s): only for a spline path

    cs = CubicSpline(u, pts, axis=0, bc_type=bc)

    grid = _grid_with_knots(u, samples)
    points = cs(grid)

    fine = np.linspace(0.0, u[-1], _CURV_OVERSAMPLE * samples)
    d1, d2 = cs(fine, 1), cs(fine, 2)
    speed = np.linalg.norm(d1, axis=1)
    kappa = np.linalg.norm(np.cross(d1, d2), axis=1) / np.maximum(speed, 1e-12) ** 3
    kmax = float(np.max(kappa))

    warns: list[str] = []
    if np.any(speed < 1e-9):
        warns.append("spline has a cusp (zero speed): the targets are badly placed")
    if max_dls_rad_m is not None and kmax > max_dls_rad_m:
        warns.append(
            f"spline curvature {kmax:.4g} rad/m exceeds the BHA's DLS {max_dls_rad_m:.4g} rad/m"
        )
    info = {
        "max_curvature_rad_m": kmax,
        "vertical_start": bool(vertical_start),
        "knots_u_m": u.tolist(),
    }
    return ReferencePath.from_points(points, "spline", warns, info)


def _grid_with_knots(u: np.ndarray, samples: int) -> np.ndarray:
    """`samples` values over [0, u[-1]] that contain every knot of `u` exactly."""
    grid = np.linspace(0.0, u[-1], samples)
    idx = [int(np.argmin(np.abs(grid - uk))) for uk in u]
    if len(set(idx)) == len(idx):
        grid[idx] = u
        return grid
    return np.union1d(grid, u)
