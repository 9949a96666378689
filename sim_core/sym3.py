"""A symmetric 3×3 matrix (a covariance) by its six entries, as the Frame and the wire carry it."""

from __future__ import annotations

import numpy as np

SYM3 = ("xx", "yy", "zz", "xy", "xz", "yz")  # a symmetric 3×3 matrix by its six entries


# the entries of SYM3 (index arrays: numpy turns index tuples into arrays on every call)
_ROWS, _COLS = np.array((0, 1, 2, 0, 0, 1)), np.array((0, 1, 2, 1, 2, 2))


def sym3_parts(m: np.ndarray) -> np.ndarray:
    """(xx, yy, zz, xy, xz, yz) of a symmetric 3×3 matrix."""
    return np.asarray(m, dtype=float)[_ROWS, _COLS]


def sym3_matrix(v: np.ndarray) -> np.ndarray:
    """The symmetric 3×3 matrix of its (xx, yy, zz, xy, xz, yz) entries."""
    xx, yy, zz, xy, xz, yz = (float(a) for a in v)
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
