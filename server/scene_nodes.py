"""Small helpers for Viser scene nodes, shared by the scene's parts."""

from __future__ import annotations

import numpy as np


def segments(points: np.ndarray) -> np.ndarray:
    """(N − 1, 2, 3) float32 line segments joining consecutive points of an (N, 3) polyline."""
    p = np.asarray(points, dtype=np.float32)
    return np.stack([p[:-1], p[1:]], axis=1)


def remove_all(handles: list) -> None:
    """Remove scene nodes newest first: a child goes before its parent (removing a parent
    removes its children, and removing a removed node again is an error)."""
    for h in reversed(handles):
        h.remove()
