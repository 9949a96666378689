"""Reference well path: a dense polyline in {I} with arc length, tangent, curvature, projection.

Frame: everything in {I} (x north, y east, z down), metres; arc length s in metres from the first
point. The path is what the twin's controllers track (SPEC §6; thesis §6.4). Paths come from the
builders in `spline.py`, `circle.py` (and any builder registered in `PATH_BUILDERS`).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim_core.frames import norm

#: Default forward search window of `ReferencePath.project` when a hint is given (m).
DEFAULT_WINDOW_M = 0.05
#: Default back margin of `ReferencePath.project` behind the hint (m).
DEFAULT_BACK_M = 1e-3
_DUP_TOL_M = 1e-12


@dataclass(frozen=True, eq=False)
class ReferencePath:
    """A reference path sampled densely in {I}.

    points_i: (N, 3) points in {I}, m, N ≥ 2.
    s_m: (N,) cumulative arc length (chord sum) from the first point, m; s_m[0] = 0, increasing.
    method: the builder's name ("spline", "circle", …).
    warnings: human-readable planning warnings (e.g. nearly collinear targets).
    info: builder facts, e.g. {"radius_m": …, "dls_rad_m": …, "max_curvature_rad_m": …}.
    """

    points_i: np.ndarray
    s_m: np.ndarray
    method: str
    warnings: tuple[str, ...] = ()
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        p = np.array(self.points_i, dtype=float)
        s = np.array(self.s_m, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2:
            raise ValueError(f"points_i must have shape (N, 3) with N >= 2, got {p.shape}")
        if s.shape != (p.shape[0],):
            raise ValueError(f"s_m must have shape ({p.shape[0]},), got {s.shape}")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(s))):
            raise ValueError("points_i and s_m must be finite")
        if abs(s[0]) > 1e-12 or np.any(np.diff(s) <= 0.0):
            raise ValueError("s_m must start at 0 and increase strictly")
        p.setflags(write=False)
        s.setflags(write=False)
        object.__setattr__(self, "points_i", p)
        object.__setattr__(self, "s_m", s)
        object.__setattr__(self, "warnings", tuple(self.warnings))
        object.__setattr__(self, "info", dict(self.info))
        object.__setattr__(self, "_kappa", _vertex_curvature(p, s))
        # per-path constants of the queries the loop makes (the same numbers, worked out once)
        seg = p[1:] - p[:-1]
        seg_len = s[1:] - s[:-1]
        seg_len2 = seg_len**2
        for a in (seg, seg_len2):
            a.setflags(write=False)
        object.__setattr__(self, "_seg", seg)
        object.__setattr__(self, "_seg_len2", seg_len2)
        object.__setattr__(self, "_length", float(s[-1]))
        object.__setattr__(self, "_tangents", {})
        # the same numbers as Python floats, for the scalar queries (numpy's per-call cost on
        # one 3-vector or one element is above the arithmetic's)
        object.__setattr__(self, "_s_list", s.tolist())
        object.__setattr__(self, "_seg_len_list", seg_len.tolist())
        object.__setattr__(self, "_p_rows", [tuple(r) for r in p.tolist()])
        object.__setattr__(self, "_seg_rows", [tuple(r) for r in seg.tolist()])

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_points(
        cls,
        points: np.ndarray,
        method: str,
        warnings: tuple[str, ...] | list[str] = (),
        info: dict[str, Any] | None = None,
    ) -> ReferencePath:
        """Path through `points` (N, 3) in {I}, m; s = cumulative chord length.

        Consecutive duplicate points (closer than 1e-12 m) are dropped.
        """
        p = np.asarray(points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"points must have shape (N, 3), got {p.shape}")
        if len(p) == 0:
            raise ValueError("points is empty")
        keep = np.ones(len(p), dtype=bool)
        keep[1:] = np.linalg.norm(np.diff(p, axis=0), axis=1) > _DUP_TOL_M
        p = p[keep]
        if len(p) < 2:
            raise ValueError("a path needs at least two distinct points")
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        return cls(p, s, method, tuple(warnings), dict(info or {}))

    # ------------------------------------------------------------------ queries
    @property
    def length_m(self) -> float:
        """Total arc length, m."""
        return self._length  # type: ignore[attr-defined]

    def point_at(self, s: float) -> np.ndarray:
        """Point (3,) in {I} at arc length s (m), linear between samples, s clamped to [0, L]."""
        sc = min(max(float(s), 0.0), self._length)  # type: ignore[attr-defined]
        i = self._segment(sc)
        s0, s1 = self._s_list[i], self._s_list[i + 1]  # type: ignore[attr-defined]
        w = (sc - s0) / (s1 - s0)
        # points_i[i] + w·seg[i] worked out on floats: the same products and sums
        px, py, pz = self._p_rows[i]  # type: ignore[attr-defined]
        dx, dy, dz = self._seg_rows[i]  # type: ignore[attr-defined]
        return np.array((px + w * dx, py + w * dy, pz + w * dz))

    def points_at(self, s: np.ndarray) -> np.ndarray:
        """`point_at` for each arc length of s (k,): points (k, 3) in {I}, the same numbers."""
        sc = np.minimum(np.maximum(np.asarray(s, dtype=float), 0.0), self.length_m)
        i = np.searchsorted(self.s_m, sc, side="right") - 1
        i = np.minimum(np.maximum(i, 0), len(self.s_m) - 2)
        s0, s1 = self.s_m[i], self.s_m[i + 1]
        w = (sc - s0) / (s1 - s0)
        p0 = self.points_i[i]
        return p0 + w[:, None] * (self.points_i[i + 1] - p0)

    def _segment(self, s: float) -> int:
        i = bisect.bisect_right(self._s_list, float(s)) - 1  # type: ignore[attr-defined]
        return min(max(i, 0), len(self.s_m) - 2)

    def tangent_at(self, s: float) -> np.ndarray:
        """Unit tangent (3,) in {I} of the sample segment holding s (m; clamped to the path);
        read-only (one array per segment, worked out on first use)."""
        i = self._segment(s)
        cache = self._tangents  # type: ignore[attr-defined]
        t = cache.get(i)
        if t is None:
            d = self._seg[i]  # type: ignore[attr-defined]
            t = d / norm(d)
            t.setflags(write=False)
            cache[i] = t
        return t

    def curvature_at(self, s: float) -> float:
        """Curvature (rad/m) at s, from the turning angles of the dense samples (interpolated)."""
        sc = min(max(float(s), 0.0), self.length_m)
        return float(np.interp(sc, self.s_m, self._kappa))  # type: ignore[attr-defined]

    def max_curvature_rad_m(self) -> float:
        """Largest sampled curvature, rad/m (a kink shows as angle / segment length)."""
        return float(np.max(self._kappa))  # type: ignore[attr-defined]

    def project(
        self,
        p_i: np.ndarray,
        s_hint: float | None = None,
        window_m: float | None = None,
        back_m: float = DEFAULT_BACK_M,
    ) -> float:
        """Arc length s (m) of the path point closest to `p_i` (in {I}, m).

        Without `s_hint` the whole path is searched. With it, only s in
        [s_hint − back_m, s_hint + window_m] (window_m defaults to DEFAULT_WINDOW_M), so the
        answer stays on the branch near the hint even where the path passes close to itself.
        """
        p = np.asarray(p_i, dtype=float).reshape(3)
        if s_hint is None:
            i0, i1 = 0, len(self._seg_len_list)  # type: ignore[attr-defined]
            t = np.minimum(np.maximum(self._segment_t(p, i0, i1), 0.0), 1.0)
        else:
            w = DEFAULT_WINDOW_M if window_m is None else float(window_m)
            lo = min(max(float(s_hint) - max(back_m, 0.0), 0.0), self.length_m)
            hi = min(max(float(s_hint) + max(w, 0.0), lo), self.length_m)
            i0, i1 = self._window(lo, hi)
            t = self._segment_t(p, i0, i1)
            t_first, t_last = float(t[0]), float(t[-1])
            # clip(x, 0, 1) as min(max(x, 0), 1): the same numbers, without np.clip's overhead
            t = np.minimum(np.maximum(t, 0.0), 1.0)
            # Only the first segment may start before lo and only the last end after hi; the
            # ones between lie inside [lo, hi] (their bounds on t are exactly 0 and 1)
            t[0] = self._clip_to_window(t_first, i0, lo, hi)
            if i1 - i0 > 1:
                t[-1] = self._clip_to_window(t_last, i1 - 1, lo, hi)
        a = self.points_i[i0:i1]
        r = p - (a + t[:, None] * self._seg[i0:i1])  # type: ignore[attr-defined]
        k = int(np.einsum("ij,ij->i", r, r).argmin())
        s0 = self._s_list[i0 + k]  # type: ignore[attr-defined]
        return s0 + float(t[k]) * self._seg_len_list[i0 + k]  # type: ignore[attr-defined]

    def _window(self, lo: float, hi: float) -> tuple[int, int]:
        """Indices [i0, i1) of the sample segments that overlap the arc lengths [lo, hi] (m):
        s_m[i0] <= lo and s_m[i1] >= hi; at least one segment (the last one for lo = L)."""
        s = self._s_list  # type: ignore[attr-defined]
        n_seg = len(s) - 1
        i0 = min(max(bisect.bisect_right(s, lo) - 1, 0), n_seg - 1)
        i1 = min(bisect.bisect_left(s, hi), n_seg)
        return i0, max(i1, i0 + 1)

    def _segment_t(self, p: np.ndarray, i0: int, i1: int) -> np.ndarray:
        """Unclipped parameter t of the foot of `p` on each segment i0 … i1 − 1 (0 at its
        start, 1 at its end)."""
        a = self.points_i[i0:i1]
        d = self._seg[i0:i1]  # type: ignore[attr-defined]
        return np.einsum("ij,ij->i", p - a, d) / self._seg_len2[i0:i1]  # type: ignore[attr-defined]

    def _clip_to_window(self, t: float, i: int, lo: float, hi: float) -> float:
        """t on segment i clipped to the part of it inside the arc lengths [lo, hi] (m)."""
        s0, seg_len = self._s_list[i], self._seg_len_list[i]  # type: ignore[attr-defined]
        t_lo = min(max((lo - s0) / seg_len, 0.0), 1.0)
        t_hi = min(max((hi - s0) / seg_len, 0.0), 1.0)
        return min(max(t, t_lo), t_hi)


def _vertex_curvature(p: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Curvature at each sample: turning angle / mean adjacent segment length (rad/m)."""
    n = len(p)
    kappa = np.zeros(n)
    if n < 3:
        return kappa
    d = np.diff(p, axis=0)
    a, b = d[:-1], d[1:]
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    dot = np.einsum("ij,ij->i", a, b)
    ang = np.arctan2(cross, dot)
    ds = np.diff(s)
    kappa[1:-1] = ang / (0.5 * (ds[:-1] + ds[1:]))
    kappa[0], kappa[-1] = kappa[1], kappa[-2]
    kappa.setflags(write=False)
    return kappa


def angle_between(u: np.ndarray, v: np.ndarray) -> float:
    """Angle (rad, in [0, π]) between two non-zero vectors."""
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    return math.atan2(float(np.linalg.norm(np.cross(u, v))), float(u @ v))
