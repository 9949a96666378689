"""The twin grades its own estimate where the truth is known (simulation).

NEES (normalised estimation error squared): ε = eᵀ·P⁻¹·e for the error e of an estimate with
covariance P. For a consistent filter ε ~ χ²(dof); averaged over n independent runs, n·ε̄ ~
χ²(n·dof), so ε̄ lies inside [χ²_{0.025}(n·dof), χ²_{0.975}(n·dof)]/n 95 % of the time
(Bar-Shalom, Li, Kirubarajan, "Estimation with Applications to Tracking", §5.4).

Hit probabilities come true or not: the predicted probability of passing within r of a target
(`hit_probability`) against whether the true hole did (its closest approach ≤ r). Over many
predictions: a reliability table, the mean predicted against the observed frequency, and the
Brier score against always predicting the base rate.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import gammaincinv

from sim_core.survey_mode import inc_az, inc_az_jacobian
from sim_core.telemetry import sym3_matrix


def nees(error: np.ndarray, cov: np.ndarray) -> float:
    """eᵀ·P⁻¹·e (dimensionless; nan for a singular P)."""
    e = np.atleast_1d(np.asarray(error, dtype=float))
    p = np.atleast_2d(np.asarray(cov, dtype=float))
    try:
        return float(e @ np.linalg.solve(p, e))
    except np.linalg.LinAlgError:  # a singular covariance: no finite NEES
        return math.nan


def nees_band(dof: int, runs: int, level: float = 0.95) -> tuple[float, float]:
    """Two-sided `level` band of the NEES averaged over `runs` runs of `dof` dimensions: the
    χ²(dof·runs) quantiles over `runs`."""
    a = (1.0 - level) / 2.0
    n = dof * runs
    return float(chi2_quantile(a, n) / runs), float(chi2_quantile(1.0 - a, n) / runs)


def chi2_quantile(q: float, dof: float) -> float:
    """The χ²(dof) quantile at probability q, as scipy.stats.chi2.ppf computes it (through
    the inverse regularised incomplete gamma function) without importing scipy.stats (~0.3 s)."""
    return 2.0 * float(gammaincinv(dof / 2.0, q))


def graded_hits(
    hits: list[dict], true_misses_m: list[float], radii_m: tuple[float, float]
) -> list[dict]:
    """Per target: the probabilities recorded at its depth and whether the truth came within r.

    `hits`: TargetHit.as_dict() entries recorded when the estimated bit passed each target's
    depth; `true_misses_m`: the true hole's closest approach to each target (m).
    """
    out = []
    for h in hits:
        k = int(h["index"])
        miss = float(true_misses_m[k])
        out.append(
            {
                "index": k,
                "probability": h["probability"],
                "hit": bool(miss <= radii_m[0]),
                "probability_user": h["probability_user"],
                "hit_user": bool(miss <= radii_m[1]),
                "true_miss_m": miss,
            }
        )
    return out


def self_grade(
    est_pos_i: np.ndarray,
    pos_cov_i: np.ndarray,
    true_pos_i: np.ndarray,
    hits: list[dict],
    true_misses_m: list[float],
    radii_m: tuple[float, float],
) -> dict:
    """The summary's self-grade: NEES of the final bit position and the graded hit calls."""
    e = np.asarray(est_pos_i, dtype=float) - np.asarray(true_pos_i, dtype=float)
    value = nees(e, pos_cov_i)
    return {
        "bit_position_nees": value if math.isfinite(value) else None,
        "bit_position_error_m": float(np.linalg.norm(e)),
        "bit_position_sigma_m": float(math.sqrt(max(np.trace(pos_cov_i), 0.0))),
        "nees_band_95_one_run": list(nees_band(3, 1)),
        "radii_m": [float(radii_m[0]), float(radii_m[1])],
        "hits": graded_hits(hits, true_misses_m, radii_m),
    }


# ----------------------------------------------------------------------------- one run's grades
def run_grades(frames: list, min_distance_m: float = 0.10) -> dict:
    """Grades of one simulated run from its Frames (truth known).

    - `nees_pos`: NEES of the final bit position (3 dof);
    - `nees_inc`, `nees_az`: NEES of the BHA axis's inclination and azimuth at the end (1 dof
      each), from the estimated (θ, ψ) and their covariance;
    - `roll_bias_deg`: mean estimated − true roll over DIRECTIONAL_DRILLING;
    - `end_error_m`: |estimated − true bit| at the end;
    - `dls_diff_deg_m`, `tool_face_diff_deg`: |guidance from the estimate − from the truth| for
      the next target, every guidance refresh in DIRECTIONAL_DRILLING while that target is more
      than `min_distance_m` away (truth's distance);
    - `dls_z`, `tool_face_z`: the same differences over the guidance's own 1σ (where it has
      one): for an honest ± their median is that of |N(0, 1)|, 0.674;
    - `hits`: the at-depth hit probabilities (`TargetPassed.hit`) of each target.
    """
    last = frames[-1]
    roll, d_dls, d_tf, z_dls, z_tf = [], [], [], [], []
    hits = []
    prev_guidance = None
    for f in frames:
        for tp in f.targets_passed:
            if tp.hit is not None:
                hits.append(tp.hit.as_dict())
        if f.mode != "DIRECTIONAL_DRILLING" or f.truth is None:
            continue
        roll.append(math.remainder(float(f.est_euler[0] - f.truth.euler[0]), 2.0 * math.pi))
        k = f.next_target
        if f.guidance is prev_guidance or not f.guidance_truth or k >= len(f.guidance):
            continue
        prev_guidance = f.guidance
        ge, gt = f.guidance[k], f.guidance_truth[k]
        if gt.distance_3d_m <= min_distance_m:
            continue
        d_dls.append(abs(ge.dls_required_deg_m - gt.dls_required_deg_m))
        if ge.dls_required_std_rad_m > 0.0:  # False for nan
            z_dls.append(
                abs(ge.dls_required_rad_m - gt.dls_required_rad_m) / ge.dls_required_std_rad_m
            )
        dtf = math.remainder(ge.tool_face_rad - gt.tool_face_rad, 2.0 * math.pi)
        if math.isfinite(dtf):
            d_tf.append(abs(math.degrees(dtf)))
            if ge.tool_face_std_rad > 0.0:
                z_tf.append(abs(dtf) / ge.tool_face_std_rad)
    e = last.est_pos_i - last.truth.pos_i
    th, ps = float(last.est_euler[1]), float(last.est_euler[2])
    ia_e = inc_az(th, ps)
    ia_t = inc_az(float(last.truth.euler[1]), float(last.truth.euler[2]))
    jac = inc_az_jacobian(th, ps)
    cov_tp = sym3_matrix(last.est_euler_cov)[1:3, 1:3]
    cov_ia = jac @ cov_tp @ jac.T
    d_inc = float(ia_e[0] - ia_t[0])
    d_az = math.remainder(float(ia_e[1] - ia_t[1]), 2.0 * math.pi)
    return {
        "nees_pos": nees(e, sym3_matrix(last.est_pos_cov_i)),
        "nees_inc": d_inc**2 / cov_ia[0, 0],
        "nees_az": d_az**2 / cov_ia[1, 1],
        "roll_bias_deg": math.degrees(float(np.mean(roll))) if roll else math.nan,
        "end_error_m": float(np.linalg.norm(e)),
        "dls_diff_deg_m": d_dls,
        "tool_face_diff_deg": d_tf,
        "dls_z": z_dls,
        "tool_face_z": z_tf,
        "hits": hits,
    }
