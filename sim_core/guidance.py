"""Rig-floor guidance (SPEC §9; Drillbotics 2020 rule): what it takes to hit each target.

For the bit position p, the unit hole tangent t and a target T (all in {I}, metres):
    d = T − p,  d⊥ = d − (d·t)·t
The single constant-curvature arc that leaves p along t and passes through T has
    DLS_req = 2·|d⊥| / |d|²   (rad/m),   bend (tool face) towards d⊥,
    arc length = 2·atan2(|d⊥|, d·t) / DLS_req   (= |d| when d⊥ = 0).

Tool face conventions (all vectors in {I}: x north, y east, z down):
- gravity tool face (GTF): angle of the bend from the high side of the hole (−z projected off t),
  clockwise looking down-hole, in [0, 2π): 0 build, π/2 right, π drop, 3π/2 left. Undefined in a
  vertical hole.
- magnetic tool face (MTF): azimuth of the bend projected on the horizontal, from north clockwise
  seen from above, in [0, 2π); used near vertical (inclination < 5° by default). Near vertical
  the twin's roll φ equals the MTF (φ = 0 bends north, φ = π/2 east; SPEC §1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_core.frames import (
    TWO_PI,
    bit_direction_i_xyz,
    cross,
    inclination_azimuth,
    norm,
    wrap_to_pi,
)


@dataclass(frozen=True)
class Arc:
    """The constant-curvature arc from (p, t) through a target."""

    dls_rad_m: float  # curvature needed, rad/m
    bend_dir_i: np.ndarray  # unit vector across the hole towards the target (zeros if straight)
    arc_length_m: float  # along the arc from p to the target
    distance_m: float  # |d|
    across_m: float  # |d⊥|
    along_m: float  # d·t (negative: the target is behind the bit)


def _vec3(v) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


def arc_to_target(p_i: np.ndarray, t_i: np.ndarray, target_i: np.ndarray) -> Arc:
    """Constant-curvature arc from position `p_i` with unit tangent `t_i` through `target_i`."""
    dls, bend, arc_len, dist, across, along = _arc(*_vec3(p_i), *_vec3(t_i), *_vec3(target_i))
    return Arc(dls, np.zeros(3) if bend is None else np.array(bend), arc_len, dist, across, along)


def _arc(px, py, pz, tx, ty, tz, qx, qy, qz):
    """`arc_to_target` over floats: (DLS, the unit bend (3 floats, None when straight), arc
    length, |d|, |d⊥|, d·t) — plain floats, as this runs in the loop and for every target on
    every guidance update."""
    n = math.sqrt(tx * tx + ty * ty + tz * tz)
    tx, ty, tz = tx / n, ty / n, tz / n
    dx, dy, dz = qx - px, qy - py, qz - pz
    along = dx * tx + dy * ty + dz * tz
    ex, ey, ez = dx - along * tx, dy - along * ty, dz - along * tz
    across = math.sqrt(ex * ex + ey * ey + ez * ez)
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dist < 1e-12:
        return 0.0, None, 0.0, 0.0, 0.0, 0.0
    dls = 2.0 * across / dist**2
    if across < 1e-12 * max(dist, 1.0):
        # straight ahead (or straight behind: no finite arc; report a half turn)
        if along >= 0:
            return 0.0, None, dist, dist, 0.0, along
        return math.inf, None, math.inf, dist, 0.0, along
    arc_len = 2.0 * math.atan2(across, along) / dls
    return dls, (ex / across, ey / across, ez / across), arc_len, dist, across, along


# ----------------------------------------------------------------------------- tool face
_EPS = 1e-12
DEFAULT_MAGNETIC_BELOW_INC_RAD = math.radians(5.0)


def _unit(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / norm(v)  # np.linalg.norm's number (√(v·v)) without its overhead


def _wrap_2pi(a: float) -> float:
    """Angle in [0, 2π) (a tiny negative angle maps to 0, not to 2π after rounding)."""
    a = a % TWO_PI
    return 0.0 if a >= TWO_PI else a


def _high_side(tx: float, ty: float, tz: float) -> tuple[float, float, float] | None:
    """Unit −z projected off the unit tangent t (floats), None for a vertical hole."""
    hx, hy, hz = tz * tx, tz * ty, -1.0 + tz * tz  # up − (up·t)·t with up = (0, 0, −1)
    n = math.sqrt(hx * hx + hy * hy + hz * hz)
    if n < _EPS:
        return None
    return hx / n, hy / n, hz / n


def high_side_i(t_i: np.ndarray) -> np.ndarray:
    """Unit high-side direction of a hole with tangent `t_i` ({I}): −z projected off t.

    Returns nan×3 when the hole is vertical (|sin inclination| < 1e-12), where the high side is
    undefined.
    """
    tx, ty, tz = _vec3(_unit(t_i))
    h = _high_side(tx, ty, tz)
    return np.full(3, math.nan) if h is None else np.array(h)


def tool_face_gravity(t_i: np.ndarray, dir_i: np.ndarray) -> float:
    """Gravity tool face (rad, [0, 2π)) of the bend direction `dir_i` for hole tangent `t_i`.

    Both vectors in {I} (x north, y east, z down). The bend direction is first projected off t.
    GTF is the angle from the high side h (−z projected off t) to the bend, clockwise for an
    observer looking down-hole (along t): with the right-hand side r = t × h,
        GTF = atan2(dir·r, dir·h)  mod 2π,
    so 0 = high side (build), π/2 = right (turn clockwise seen from above), π = low side (drop),
    3π/2 = left. Returns nan when the hole is vertical (no high side) or the bend is along t.
    """
    return _tool_face_gravity(*_vec3(t_i), *_vec3(dir_i))


def _tool_face_gravity(tx, ty, tz, dx, dy, dz) -> float:
    """`tool_face_gravity` over floats (t need not be unit)."""
    n = math.sqrt(tx * tx + ty * ty + tz * tz)
    tx, ty, tz = tx / n, ty / n, tz / n
    h = _high_side(tx, ty, tz)
    dt = dx * tx + dy * ty + dz * tz
    dx, dy, dz = dx - dt * tx, dy - dt * ty, dz - dt * tz
    if h is None or math.sqrt(dx * dx + dy * dy + dz * dz) < _EPS:
        return math.nan
    hx, hy, hz = h
    rx, ry, rz = ty * hz - tz * hy, tz * hx - tx * hz, tx * hy - ty * hx  # r = t × h
    return _wrap_2pi(math.atan2(dx * rx + dy * ry + dz * rz, dx * hx + dy * hy + dz * hz))


def tool_face_magnetic(dir_i: np.ndarray) -> float:
    """Magnetic tool face (rad, [0, 2π)): the azimuth of the bend direction `dir_i` ({I}).

    The bend is projected on the horizontal plane; the angle is from north, clockwise seen from
    above (0 north, π/2 east), as for hole azimuth. Used when the hole is near vertical, where the
    gravity tool face is undefined. Near vertical it equals the twin's roll φ (φ = 0 bends north,
    φ = π/2 east; SPEC §1). Returns nan when the bend has no horizontal component.
    """
    return _tool_face_magnetic(*_vec3(dir_i))


def _tool_face_magnetic(dx, dy, dz) -> float:
    """`tool_face_magnetic` over floats."""
    if math.hypot(dx, dy) < _EPS * max(1.0, math.sqrt(dx * dx + dy * dy + dz * dz)):
        return math.nan
    return _wrap_2pi(math.atan2(dy, dx))


def bend_direction_from_tool_face(
    t_i: np.ndarray, tool_face_rad: float, mode: str = "gravity"
) -> np.ndarray:
    """Unit bend direction across the hole ({I}) for a tool face; inverse of the two above.

    mode "gravity": cos(GTF)·h + sin(GTF)·(t × h). mode "magnetic": the unit vector ⟂ t whose
    horizontal projection points at azimuth `tool_face_rad` (needs a non-horizontal hole).
    """
    t = _unit(t_i)
    if mode == "gravity":
        h = high_side_i(t)
        return math.cos(tool_face_rad) * h + math.sin(tool_face_rad) * cross(t, h)
    if mode == "magnetic":
        u = np.array([math.cos(tool_face_rad), math.sin(tool_face_rad), 0.0])
        # n = u + β·e_z with n·t = 0
        if abs(t[2]) < _EPS:
            raise ValueError("magnetic tool face is undefined for a horizontal hole")
        n = u - (float(u @ t) / t[2]) * np.array([0.0, 0.0, 1.0])
        return n / np.linalg.norm(n)
    raise ValueError(f"unknown tool face mode {mode!r}")


# ----------------------------------------------------------------------------- per target
@dataclass(frozen=True)
class TargetGuidance:
    """What the rig floor shows for one target (SPEC §9). Frame {I}; SI units unless named.

    Angles in rad; `dls_required_deg_m` in degrees per metre. Tool faces are nan when no bend is
    needed (target straight ahead) or when undefined (gravity tool face in a vertical hole).
    """

    index: int  # position in the target list
    target_i: tuple[float, float, float]  # target in {I}, m
    dls_required_rad_m: float  # 2|d⊥|/|d|², rad/m (inf: straight behind the bit)
    dls_required_deg_m: float  # same in °/m
    bha_dls_rad_m: float  # the BHA's dogleg capability, rad/m
    reachable: bool  # dls_required ≤ bha_dls (geometry only; see `remaining`)
    distance_3d_m: float  # |d|
    distance_across_m: float  # |d⊥|
    along_hole_m: float  # d·t (negative: behind the bit)
    arc_length_m: float  # along the constant-curvature arc to the target
    azimuth_to_target_rad: float  # azimuth of the straight line p→T, [0, 2π)
    inclination_to_target_rad: float  # inclination of the straight line p→T
    bend_dir_i: tuple[float, float, float]  # unit d⊥ (zeros when straight ahead)
    tool_face_gravity_rad: float  # GTF of the bend, [0, 2π)
    tool_face_magnetic_rad: float  # azimuth of the bend, [0, 2π)
    tool_face_mode: str  # "gravity" or "magnetic": which one to set
    tool_face_rad: float  # the tool face to set, in `tool_face_mode`
    remaining: bool  # False once the bit is deeper (TVD) than the target or flagged passed
    dls_required_std_rad_m: float = math.nan  # ± (1σ) from the estimate's covariance, rad/m
    tool_face_std_rad: float = math.nan  # ± (1σ) of the tool face to set, rad

    @classmethod
    def of(cls, values: dict) -> TargetGuidance:
        """The guidance with these values of every field: `TargetGuidance(**values)` without
        the frozen `__init__`'s one `object.__setattr__` per field (the loop builds a few every
        guidance refresh). `values` must name every field."""
        g = object.__new__(cls)
        g.__dict__.update(values)
        return g

    def with_std(self, dls_required_std_rad_m: float, tool_face_std_rad: float) -> TargetGuidance:
        """`dataclasses.replace(self, dls_required_std_rad_m=…, tool_face_std_rad=…)`: the same
        guidance with its ± (rad/m, rad), without `replace`'s cost."""
        g = object.__new__(type(self))
        values = g.__dict__
        values.update(self.__dict__)
        values["dls_required_std_rad_m"] = dls_required_std_rad_m
        values["tool_face_std_rad"] = tool_face_std_rad
        return g

    def as_dict(self) -> dict:
        """Rig-floor numbers in display units (°/m, degrees, m); None for undefined angles.

        A target that is no longer remaining (the bit is at or below its depth) keeps its
        distances, but the steering numbers — DLS required, reachable, the direction to it and
        the tool face — are None: an arc back up to a target the bit has reached means nothing
        (a few mm away it asks for thousands of °/m and points up-hole)."""
        steer = self.remaining

        def deg(a: float) -> float | None:
            return None if math.isnan(a) or not steer else math.degrees(a)

        return {
            "index": self.index,
            "dls_required_deg_m": self.dls_required_deg_m if steer else None,
            "bha_dls_deg_m": math.degrees(self.bha_dls_rad_m),
            "reachable": self.reachable if steer else None,
            "distance_3d_m": self.distance_3d_m,
            "distance_across_m": self.distance_across_m,
            "along_hole_m": self.along_hole_m,
            "arc_length_m": self.arc_length_m,
            "azimuth_to_target_deg": deg(self.azimuth_to_target_rad),
            "inclination_to_target_deg": deg(self.inclination_to_target_rad),
            "tool_face_deg": deg(self.tool_face_rad),
            "tool_face_mode": self.tool_face_mode,
            "remaining": self.remaining,
            "dls_required_std_deg_m": deg(self.dls_required_std_rad_m),
            "tool_face_std_deg": deg(self.tool_face_std_rad),
        }


def _passed_mask(passed, n: int) -> list[bool]:
    if passed is None:
        return [False] * n
    items = list(passed)
    if len(items) == n and all(isinstance(x, (bool, np.bool_)) for x in items):
        return [bool(x) for x in items]
    idx = {int(i) for i in items}
    return [i in idx for i in range(n)]


def guidance_for_targets(
    p_i: np.ndarray,
    t_i: np.ndarray,
    targets_i,
    bha_dls_rad_m: float,
    passed=None,
    magnetic_below_inc_rad: float = DEFAULT_MAGNETIC_BELOW_INC_RAD,
) -> list[TargetGuidance]:
    """Guidance to every target from bit position `p_i` with hole tangent `t_i` (both {I}).

    `targets_i`: (N, 3) targets in {I}, m. `bha_dls_rad_m`: the BHA's curvature capability.
    `passed`: None, a length-N sequence of bools, or an iterable of target indices already
    passed; a target is also passed when the bit's TVD (p_z) is deeper than the target's z.
    The tool face to set is the gravity tool face, or the magnetic one when the hole inclination
    is below `magnetic_below_inc_rad` (default 5°) or the gravity one is undefined.
    """
    p = np.asarray(p_i, dtype=float)
    t = _unit(t_i)
    targets = targets_i
    if not (type(targets) is np.ndarray and targets.ndim == 2 and targets.dtype == float):
        targets = np.atleast_2d(np.asarray(targets_i, dtype=float))
    mask = _passed_mask(passed, len(targets))
    inc_hole, _ = inclination_azimuth(t)
    pt = (*p.tolist(), *t.tolist())
    pz, bha_dls = pt[2], float(bha_dls_rad_m)
    out: list[TargetGuidance] = []
    # the rows of `targets − p` are each target's `tgt − p` (the same elementwise differences)
    for k, (d, q) in enumerate(zip(targets - p, targets.tolist(), strict=True)):
        dls, bend, arc_len, dist, across, along = _arc(*pt, *q)
        if dist > 0.0:
            inc_to, az_to = inclination_azimuth(d)
        else:
            inc_to, az_to = math.nan, math.nan
        if across > 0.0 and math.isfinite(dls):
            gtf = _tool_face_gravity(*pt[3:6], *bend)
            mtf = _tool_face_magnetic(*bend)
        else:
            gtf = mtf = math.nan
        mode = "magnetic" if inc_hole < magnetic_below_inc_rad or math.isnan(gtf) else "gravity"
        out.append(
            TargetGuidance.of(
                {
                    "index": k,
                    "target_i": (q[0], q[1], q[2]),
                    "dls_required_rad_m": dls,
                    "dls_required_deg_m": math.degrees(dls),
                    "bha_dls_rad_m": bha_dls,
                    "reachable": dls <= bha_dls * (1.0 + 1e-12),
                    "distance_3d_m": dist,
                    "distance_across_m": across,
                    "along_hole_m": along,
                    "arc_length_m": arc_len,
                    "azimuth_to_target_rad": az_to,
                    "inclination_to_target_rad": inc_to,
                    "bend_dir_i": (0.0, 0.0, 0.0) if bend is None else bend,
                    "tool_face_gravity_rad": gtf,
                    "tool_face_magnetic_rad": mtf,
                    "tool_face_mode": mode,
                    "tool_face_rad": mtf if mode == "magnetic" else gtf,
                    "remaining": not (mask[k] or pz > q[2]),
                    "dls_required_std_rad_m": math.nan,
                    "tool_face_std_rad": math.nan,
                }
            )
        )
    return out


# ----------------------------------------------------------------------------- hole direction
def bit_direction_jacobian(phi: float, theta: float, psi: float, alpha_rad: float) -> np.ndarray:
    """∂(bit direction in {I})/∂(φ, θ, ψ), 3×3 (central differences of `bit_direction_i`)."""
    h = 1e-6
    x = (float(phi), float(theta), float(psi))
    cols = []
    for j in range(3):
        # x ± h·e_j elementwise over floats, as numpy's x ± e (the other angles ± 0.0)
        up = [v + (h if i == j else 0.0) for i, v in enumerate(x)]
        down = [v - (h if i == j else 0.0) for i, v in enumerate(x)]
        a = bit_direction_i_xyz(*up, alpha_rad)
        b = bit_direction_i_xyz(*down, alpha_rad)
        cols.append([(ai - bi) / (2.0 * h) for ai, bi in zip(a, b, strict=True)])
    return np.array(cols).T.copy()


def position_direction_cov(
    p_c: np.ndarray, attitude: np.ndarray, alpha_rad: float, r_i_ic: np.ndarray
) -> np.ndarray:
    """6×6 covariance of (bit position, hole direction) in {I} from the filter's covariance.

    `p_c`: the filter's covariance with position rows 0–2 and attitude rows 3–5 ({Ic}, m, rad);
    `attitude`: (φ, θ, ψ); `r_i_ic`: the rotation {Ic} → {I}. The hole direction's error is
    that of the bit direction R·Ry(α)·e1 at this attitude (first order).
    """
    jd = bit_direction_jacobian(
        float(attitude[0]), float(attitude[1]), float(attitude[2]), alpha_rad
    )
    jac = np.zeros((6, 6))
    jac[0:3, 0:3] = r_i_ic
    jac[3:6, 3:6] = jd
    return jac @ np.asarray(p_c, dtype=float)[0:6, 0:6] @ jac.T


# ----------------------------------------------------------------------------- uncertainty
def _dls_and_tool_face(x: list[float], target: list[float], magnetic: bool) -> tuple[float, float]:
    """(DLS required, the tool face) of the arc from x = (p, t) (6 floats) through `target`."""
    dls, bend, _, _, across, _ = _arc(*x, *target)
    if not (across > 0.0 and math.isfinite(dls)):
        return dls, math.nan
    tf = _tool_face_magnetic(*bend) if magnetic else _tool_face_gravity(*x[3:6], *bend)
    return dls, tf


def guidance_std(
    g: TargetGuidance, p_i: np.ndarray, t_i: np.ndarray, cov_pt_i: np.ndarray
) -> tuple[float, float]:
    """(σ of DLS required in rad/m, σ of the tool face to set in rad) for one target.

    First-order propagation of the 6×6 covariance of (bit position, hole direction) in {I}
    through the guidance's arc (SPEC §9), by central differences: σ² = J·Σ·Jᵀ. The tool face
    is the one `g` says to set (gravity or magnetic); nan where it is undefined.
    """
    x0 = [*_vec3(p_i), *_vec3(t_i)]
    tgt = [float(c) for c in g.target_i]
    magnetic = g.tool_face_mode == "magnetic"
    jac = np.zeros((2, 6))
    for j in range(6):
        h = 1e-6 if j < 3 else 1e-7
        xp, xm = list(x0), list(x0)
        xp[j] += h
        xm[j] -= h
        dp, tp = _dls_and_tool_face(xp, tgt, magnetic)
        dm, tm = _dls_and_tool_face(xm, tgt, magnetic)
        jac[0, j] = (dp - dm) / (2.0 * h)
        jac[1, j] = wrap_to_pi(tp - tm) / (2.0 * h)
    cov = jac @ np.asarray(cov_pt_i, dtype=float) @ jac.T
    s_dls = math.sqrt(max(cov[0, 0], 0.0)) if math.isfinite(cov[0, 0]) else math.nan
    s_tf = math.sqrt(max(cov[1, 1], 0.0)) if math.isfinite(cov[1, 1]) else math.nan
    return s_dls, s_tf


def with_std(
    guidance: list[TargetGuidance], p_i: np.ndarray, t_i: np.ndarray, cov_pt_i: np.ndarray
) -> list[TargetGuidance]:
    """The same guidance with its ± (1σ, `guidance_std`) filled in for the remaining targets."""
    out = []
    for g in guidance:
        if g.remaining:
            g = g.with_std(*guidance_std(g, p_i, t_i, cov_pt_i))
        out.append(g)
    return out
