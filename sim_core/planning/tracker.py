"""Reference point for the steering controller: progress along the path plus an adaptive lookahead.

The thesis picks the path point closest in depth to the bit plus a fixed lookahead (§5.2.4, §6.4);
its Figs. 5.12–5.14 show that this flips the reference behind the bit where the drilled and the
reference paths cross. Here the progress s comes from `ReferencePath.project` searched only in a
short window ahead of the previous s, so it is monotone and never jumps to another branch of a path
that passes near itself, and the lookahead grows with the cross-track error:
    L = clip(lookahead_m + gain_ct·e_ct, min_lookahead_m, max_lookahead_m).
Everything in {I} (x north, y east, z down), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_core.frames import norm
from sim_core.planning.path import ReferencePath

#: How far (m) the progress may slip back between updates.
BACK_MARGIN_M = 1e-3


@dataclass(frozen=True, eq=False)
class TrackPoint:
    """One tracker output, in {I}, m.

    s_closest: arc length of the closest path point (≥ 0; beyond the end it continues along the
        final tangent, so it may exceed the path length).
    closest_i: that point (3,). ref_s, ref_i: the lookahead reference (ref_s = s_closest + L).
    cross_track_m: |bit − closest_i|. tangent_i: unit path tangent at the closest point.
    """

    s_closest: float
    closest_i: np.ndarray
    ref_s: float
    ref_i: np.ndarray
    cross_track_m: float
    tangent_i: np.ndarray


class ReferenceTracker:
    """Monotone progress along `path` and a lookahead reference point for the bit position."""

    def __init__(
        self,
        path: ReferencePath,
        lookahead_m: float = 0.02,
        window_m: float = 0.05,
        gain_ct: float = 1.0,
        min_lookahead_m: float = 0.01,
        max_lookahead_m: float = 0.08,
    ) -> None:
        if not (0.0 <= min_lookahead_m <= max_lookahead_m):
            raise ValueError("need 0 <= min_lookahead_m <= max_lookahead_m")
        if window_m <= 0.0:
            raise ValueError("window_m must be > 0")
        self.path = path
        self.lookahead_m = float(lookahead_m)
        self.window_m = float(window_m)
        self.gain_ct = float(gain_ct)
        self.min_lookahead_m = float(min_lookahead_m)
        self.max_lookahead_m = float(max_lookahead_m)
        self._s: float | None = 0.0
        self.reset()

    def reset(self, s_m: float | None = 0.0) -> None:
        """Restart progress at arc length `s_m` (m); None: search the whole path on next update."""
        self._s = None if s_m is None else float(s_m)

    def _point_ext(self, s: float) -> np.ndarray:
        """Path point at s, extended along the final tangent beyond the end."""
        L = self.path.length_m
        if s <= L:
            return self.path.point_at(s)
        return self.path.points_i[-1] + (s - L) * self.path.tangent_at(L)

    def update(self, p_i: np.ndarray) -> TrackPoint:
        """Track the bit at `p_i` (3,) in {I}, m."""
        p = np.asarray(p_i, dtype=float).reshape(3)
        path = self.path
        L = path.length_m
        if self._s is None:
            s = path.project(p)
        else:
            hint = min(self._s, L)
            s = path.project(p, s_hint=hint, window_m=self.window_m, back_m=BACK_MARGIN_M)
        if s >= L - 1e-12:
            # beyond the end: project onto the final tangent line
            t_end = path.tangent_at(L)
            s = L + max(0.0, float((p - path.points_i[-1]) @ t_end))
        if self._s is not None:
            s = max(s, self._s - BACK_MARGIN_M)
            self._s = max(self._s, s)
        else:
            self._s = s
        closest = self._point_ext(s)
        tangent = path.tangent_at(min(s, L))
        ct = norm(p - closest)
        look = min(
            max(self.lookahead_m + self.gain_ct * ct, self.min_lookahead_m), self.max_lookahead_m
        )
        ref_s = s + look
        return TrackPoint(s, closest, ref_s, self._point_ext(ref_s), ct, tangent)
