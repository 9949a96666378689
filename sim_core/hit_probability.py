"""Probability that the bit passes within a radius of each target (SPEC §9–10).

Frame {I}: x north, y east, z down, m. The bit "passes within r" of a target T when the hole's
closest approach to T is at most r (the score's miss distance, `scoring.target_errors`). Near
T the hole is nearly straight, so the closest approach is where the hole crosses the target
plane, the plane through T normal to the hole direction t, and the miss is |c − T| in it.

Forecast (`forecast_crossing`): from the estimated bit p̂ with hole direction t̂ and their
covariances, the hole is carried to the target along the arc the guidance computes (SPEC §9),
with the BHA's curvature as the limit:
    κ = min(DLS_req, DLS_BHA),  c = the arc's point of closest approach to T,
and the covariance carried along it, to first order in the errors, over the arc length s:
    δc = δp + (sin κs / κ)·δt + (bend-direction error)·(1 − cos κs)/κ + process noise,
    process noise: w_pos·T on the position, w_ω·ROP²·T³/3 from the angle random walk
    (T = s/ROP the drilling time left to the target).
At the target's depth s = 0: the estimate's own crossing and its covariance.

The well ends where the estimated bit reaches the last target's TVD (`end_tvd_m`): a target
whose plane the hole would cross only beyond that is passed closest at the well's end point,
and there the miss is the 3-D distance |p_end − T|, its probability over the ball of radius r
(`probability_within_ball`, a fixed quasi-random set of normal points).

`probability_within` integrates the 2-D Gaussian of the crossing over the disc of radius r
around T: in the covariance's principal axes (u, v), independent normals, and
    P = ∫ φ_u(u)·[Φ((√(r² − u²) − μ_v)/σ_v) − Φ((−√(r² − u²) − μ_v)/σ_v)] du
by Gauss–Legendre on u = r·sin τ over the part of [−r, r] within 9σ_u of μ_u.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, ndtri

from sim_core.sym3 import sym3_parts

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(96)
_SIGMA_FLOOR = 1e-9  # m


@functools.cache
def ball_points() -> np.ndarray:
    """Standard normal points in 3-D for the ball probability: scrambled Sobol (fixed seed),
    drawn once on first use (scipy.stats is a slow import)."""
    from scipy.stats import qmc

    u = qmc.Sobol(d=3, scramble=True, seed=0).random(4096)
    return ndtri(np.clip(u, 1e-12, 1 - 1e-12))


def plane_basis(t_i: np.ndarray) -> np.ndarray:
    """(2, 3): two unit vectors spanning the plane normal to the unit direction `t_i`."""
    t = np.asarray(t_i, dtype=float)
    t = t / np.linalg.norm(t)
    a = np.array([0.0, 0.0, 1.0]) if abs(t[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = a - float(a @ t) * t
    e1 /= np.linalg.norm(e1)
    return np.array([e1, np.cross(t, e1)])


def probability_within(mean_2d: np.ndarray, cov_2d: np.ndarray, radius_m: float) -> float:
    """P(|X| ≤ r) for X ~ N(mean, cov) in the plane (m, m²)."""
    if radius_m <= 0.0:
        return 0.0
    w, v = np.linalg.eigh(np.asarray(cov_2d, dtype=float))
    m = v.T @ np.asarray(mean_2d, dtype=float)
    su, sv = (math.sqrt(max(x, 0.0)) for x in w)
    su, sv = max(su, _SIGMA_FLOOR), max(sv, _SIGMA_FLOOR)
    if su < sv:  # integrate across the wider axis
        su, sv, m = sv, su, m[::-1]
    r = float(radius_m)
    lo = max(-r, m[0] - 9.0 * su)
    hi = min(r, m[0] + 9.0 * su)
    if hi <= lo:
        return 0.0
    t_lo, t_hi = math.asin(lo / r), math.asin(hi / r)
    tau = 0.5 * (t_hi - t_lo) * _NODES + 0.5 * (t_hi + t_lo)
    u = r * np.sin(tau)
    half = r * np.cos(tau)
    pdf_u = np.exp(-0.5 * ((u - m[0]) / su) ** 2) / (su * math.sqrt(2.0 * math.pi))
    inner = ndtr((half - m[1]) / sv) - ndtr((-half - m[1]) / sv)
    val = 0.5 * (t_hi - t_lo) * float(np.sum(_WEIGHTS * pdf_u * inner * half))
    return min(1.0, max(0.0, val))


def probability_within_ball(mean_3d: np.ndarray, cov_3d: np.ndarray, radius_m: float) -> float:
    """P(|X| ≤ r) for X ~ N(mean, cov) in 3-D (m, m²), over 4096 fixed quasi-random points."""
    w, v = np.linalg.eigh(np.asarray(cov_3d, dtype=float))
    ell = v * np.sqrt(np.clip(w, 0.0, None))
    x = np.asarray(mean_3d, dtype=float) + ball_points() @ ell.T
    return float(np.mean(np.einsum("ij,ij->i", x, x) <= radius_m**2))


@dataclass(frozen=True)
class Crossing:
    """Where the hole is forecast to pass a target: the closest approach and its covariance."""

    target: int  # index in the target list
    point_i: np.ndarray  # forecast point of closest approach, {I}, m
    offset_2d: np.ndarray  # point − target in the target plane (plane_basis of `normal_i`), m
    cov_2d: np.ndarray  # its covariance, m²
    normal_i: np.ndarray  # hole direction at the crossing (the target plane's normal)
    arc_length_m: float  # from the bit to the crossing, m (0 at the target's depth)
    offset_3d: np.ndarray | None = None  # at the well's end short of the plane: p_end − T
    cov_3d: np.ndarray | None = None  # and its 3-D covariance, m²

    @property
    def miss_m(self) -> float:
        """Forecast miss |c − T|, m."""
        off = self.offset_2d if self.offset_3d is None else self.offset_3d
        return float(np.linalg.norm(off))

    @property
    def sigma_m(self) -> float:
        """√(trace) of the crossing covariance, m."""
        cov = self.cov_2d if self.cov_3d is None else self.cov_3d
        return math.sqrt(max(float(np.trace(cov)), 0.0))

    def probability(self, radius_m: float) -> float:
        """P(the bit passes within `radius_m` of the target)."""
        if self.offset_3d is not None:
            return probability_within_ball(self.offset_3d, self.cov_3d, radius_m)
        return probability_within(self.offset_2d, self.cov_2d, radius_m)


@dataclass(frozen=True)
class ProcessNoise:
    """What grows the error ahead of the bit: spectral densities and the ROP."""

    w_pos_m2_s: float = 0.0  # position-rate noise, m²/s
    w_angle_rad2_s: float = 0.0  # Euler-rate noise, rad²/s
    rop_m_s: float = 1.0e-3  # drilling speed that turns arc length into time
    bend_dir_var_rad2: float = 0.0  # variance of the tool face the bend is set with


def forecast_crossing(
    k: int,
    p_i: np.ndarray,
    t_i: np.ndarray,
    cov_pt_i: np.ndarray,
    target_i: np.ndarray,
    bha_dls_rad_m: float,
    noise: ProcessNoise,
    end_tvd_m: float | None = None,
) -> Crossing:
    """Forecast crossing of target `k` from the bit at `p_i` with hole direction `t_i`.

    `cov_pt_i` is the 6×6 covariance of (p, t) in {I} (m², m·rad, rad²); `end_tvd_m` the TVD
    where the well ends (None: it goes on). See the module docstring for the arc and the
    first-order covariance carried along it.
    """
    p = np.asarray(p_i, dtype=float)
    t = np.asarray(t_i, dtype=float)
    t = t / np.linalg.norm(t)
    tgt = np.asarray(target_i, dtype=float)
    d = tgt - p
    along = float(d @ t)
    perp = d - along * t
    across = float(np.linalg.norm(perp))
    dist = float(np.linalg.norm(d))
    if along <= 0.0:  # at or past the target: the straight line's closest approach
        s, kappa, n = 0.0, 0.0, np.zeros(3)
    else:
        n = perp / across if across > 1e-12 else np.zeros(3)
        need = 2.0 * across / dist**2 if dist > 0.0 else 0.0
        kappa = min(need, bha_dls_rad_m)
        s = _closest_arc_length(d, t, n, kappa)
    s_end = math.inf if end_tvd_m is None else _arc_length_to_tvd(p, t, n, kappa, end_tvd_m)
    at_end = s > s_end
    if at_end:
        s = s_end
    if kappa > 1e-12:
        a, b = math.sin(kappa * s) / kappa, (1.0 - math.cos(kappa * s)) / kappa
        c = p + a * t + b * n
        t_c = math.cos(kappa * s) * t + math.sin(kappa * s) * n
    else:
        a, b = s, 0.0
        c = p + s * t
        t_c = t
    # δc = δp + a·δt (+ bend-direction and process-noise terms below)
    jac = np.hstack([np.eye(3), a * np.eye(3)])
    cov = jac @ np.asarray(cov_pt_i, dtype=float) @ jac.T
    if b > 0.0 and noise.bend_dir_var_rad2 > 0.0:
        side = np.cross(t, n)  # a tool-face error turns the bend about t
        cov += noise.bend_dir_var_rad2 * b**2 * np.outer(side, side)
    time_s = s / noise.rop_m_s if noise.rop_m_s > 0.0 else 0.0
    proj = np.eye(3) - np.outer(t_c, t_c)
    cov += noise.w_pos_m2_s * time_s * proj
    cov += noise.w_angle_rad2_s * noise.rop_m_s**2 * time_s**3 / 3.0 * proj
    if at_end:  # the well ends short of the target plane: the end point, in 3-D
        cov += (noise.w_pos_m2_s * time_s) * np.outer(t_c, t_c)  # along the hole too
        basis = plane_basis(t_c)
        return Crossing(k, c, basis @ (c - tgt), basis @ cov @ basis.T, t_c, s, c - tgt, cov)
    basis = plane_basis(t_c)
    off = basis @ (c - tgt)
    if s == 0.0:  # closest approach of the straight line through p along t
        c = p + along * t
        off = basis @ (c - tgt)
    return Crossing(k, c, off, basis @ cov @ basis.T, t_c, s)


def _arc_length_to_tvd(p: np.ndarray, t: np.ndarray, n: np.ndarray, kappa: float, tvd: float):
    """Arc length (≥ 0) at which the arc (p, t, n, κ) reaches TVD `tvd` (Newton from the
    straight-line guess; inf when it does not descend there)."""
    dz = tvd - float(p[2])
    if dz <= 0.0:
        return 0.0
    if t[2] <= 1e-9:
        return math.inf
    s = dz / float(t[2])
    for _ in range(8):
        if kappa > 1e-12:
            z = (math.sin(kappa * s) / kappa) * t[2] + ((1.0 - math.cos(kappa * s)) / kappa) * n[2]
            dzds = math.cos(kappa * s) * t[2] + math.sin(kappa * s) * n[2]
        else:
            z, dzds = s * t[2], t[2]
        if dzds <= 1e-9:
            return math.inf
        s -= (z - dz) / dzds
    return max(s, 0.0)


def _closest_arc_length(d: np.ndarray, t: np.ndarray, n: np.ndarray, kappa: float) -> float:
    """Arc length s ≥ 0 along the arc (t, n, κ) at the closest approach to d.

    In the arc's plane, with a = d·t and b = d·n, the arc is the circle of radius 1/κ about
    (0, 1/κ) and q(s) − centre = (sin κs, −cos κs)/κ: the closest point looks from the centre
    towards (a, b), κs = atan2(a, 1/κ − b), taken on [0, π]. Straight (κ = 0): s = max(a, 0).
    """
    a = float(d @ t)
    if kappa <= 1e-12:
        return max(a, 0.0)
    b = float(d @ n)
    ang = math.atan2(a, 1.0 / kappa - b)
    return max(ang, 0.0) / kappa


def brier_score(predicted: np.ndarray, observed: np.ndarray) -> float:
    """Mean squared difference between predicted probabilities and 0/1 outcomes."""
    p = np.asarray(predicted, dtype=float)
    o = np.asarray(observed, dtype=float)
    return float(np.mean((p - o) ** 2))


def reliability_table(
    predicted: np.ndarray, observed: np.ndarray, bins: int = 5
) -> list[dict[str, float]]:
    """Rows (bin low, high, count, mean predicted, observed frequency) of equal-width bins."""
    p = np.asarray(predicted, dtype=float)
    o = np.asarray(observed, dtype=float)
    edges = np.linspace(0.0, 1.0, bins + 1)
    idx = np.clip(np.digitize(p, edges[1:-1]), 0, bins - 1)
    rows = []
    for b in range(bins):
        sel = idx == b
        n = int(sel.sum())
        rows.append(
            {
                "low": float(edges[b]),
                "high": float(edges[b + 1]),
                "count": n,
                "mean_predicted": float(p[sel].mean()) if n else math.nan,
                "observed": float(o[sel].mean()) if n else math.nan,
            }
        )
    return rows


# ----------------------------------------------------------------------------- per target
@dataclass(frozen=True)
class TargetHit:
    """Hit probability of one target for the rig floor, the Frame and the summary."""

    index: int
    probability: float  # within the scoring radius
    probability_user: float  # within the user's radius
    miss_m: float  # forecast miss |c − T|, m
    sigma_m: float  # √trace of the crossing covariance, m
    arc_length_m: float  # bit to the crossing (0: recorded at the target's depth)
    at_depth: bool  # True once the estimated bit passed the target's depth (final value)
    crossing_i: tuple[float, ...] = ()  # forecast point of closest approach, {I}, m
    crossing_cov_i: tuple[float, ...] = ()  # its covariance in {I}, m² (xx, yy, zz, xy, xz, yz)

    def as_dict(self) -> dict:
        return {
            "index": self.index,
            "probability": self.probability,
            "probability_user": self.probability_user,
            "miss_m": self.miss_m,
            "sigma_m": self.sigma_m,
            "arc_length_m": self.arc_length_m,
            "at_depth": self.at_depth,
            "crossing_i": list(self.crossing_i),
            "crossing_cov_i": list(self.crossing_cov_i),
        }


def target_hit(
    k: int,
    p_i: np.ndarray,
    t_i: np.ndarray,
    cov_pt_i: np.ndarray,
    target_i: np.ndarray,
    bha_dls_rad_m: float,
    noise: ProcessNoise,
    radii_m: tuple[float, float],
    at_depth: bool = False,
    end_tvd_m: float | None = None,
) -> TargetHit:
    """`forecast_crossing` of target k and its probabilities for (scoring, user) radii."""
    c = forecast_crossing(k, p_i, t_i, cov_pt_i, target_i, bha_dls_rad_m, noise, end_tvd_m)
    cov = c.cov_3d if c.cov_3d is not None else crossing_cov_i(c)
    return TargetHit(
        index=k,
        probability=c.probability(radii_m[0]),
        probability_user=c.probability(radii_m[1]),
        miss_m=c.miss_m,
        sigma_m=c.sigma_m,
        arc_length_m=c.arc_length_m,
        at_depth=at_depth,
        crossing_i=tuple(float(v) for v in c.point_i),
        crossing_cov_i=tuple(float(v) for v in sym3_parts(cov)),
    )


def crossing_cov_i(c: Crossing) -> np.ndarray:
    """The crossing's in-plane covariance as a 3×3 matrix in {I} (m², rank 2: it lies in the
    target plane, normal to the hole direction at the crossing)."""
    basis = plane_basis(c.normal_i)
    return basis.T @ np.asarray(c.cov_2d, dtype=float) @ basis
