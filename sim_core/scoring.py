"""Score of a drilled path against the targets (SPEC §10; thesis §8.4.1, eq. 8.38–8.39).

s = Σ_i min_k |path_k − p_i|: for each target, the distance to the closest point of the path
(taken on the polyline's segments, not only its vertices); lower is better. Computed for the true
path (s_a) and for the estimated one (s_e). Also the competition's own measure: the horizontal
distance from each target to the path at the target's TVD.
"""

from __future__ import annotations

import numpy as np


def point_to_polyline_distance(path_i: np.ndarray, p_i: np.ndarray) -> float:
    """Smallest distance (m) from point `p_i` to the polyline `path_i` (N, 3)."""
    path = np.asarray(path_i, dtype=float)
    p = np.asarray(p_i, dtype=float)
    if len(path) == 1:
        return float(np.linalg.norm(path[0] - p))
    a, b = path[:-1], path[1:]
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = np.where(L2 > 0, np.einsum("ij,ij->i", p - a, ab) / np.where(L2 > 0, L2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[:, None] * ab
    return float(np.min(np.linalg.norm(closest - p, axis=1)))


def target_errors(path_i: np.ndarray, targets_i: np.ndarray) -> list[float]:
    """Per-target miss distance (m): distance from each target to the closest path point."""
    return [point_to_polyline_distance(path_i, t) for t in np.asarray(targets_i, dtype=float)]


def horizontal_miss_at_tvd(path_i: np.ndarray, target_i: np.ndarray) -> float | None:
    """Horizontal distance (m) from the target to where the path crosses the target's TVD.

    None if the path never reaches that depth.
    """
    path = np.asarray(path_i, dtype=float)
    z = float(target_i[2])
    idx = np.nonzero((path[:-1, 2] <= z) & (path[1:, 2] >= z))[0]
    if len(idx) == 0:
        return None
    best = None
    for k in idx:
        dz = path[k + 1, 2] - path[k, 2]
        w = 0.0 if dz == 0 else (z - path[k, 2]) / dz
        q = path[k] + w * (path[k + 1] - path[k])
        d = float(np.hypot(q[0] - target_i[0], q[1] - target_i[1]))
        best = d if best is None else min(best, d)
    return best
