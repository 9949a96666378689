"""A symmetric 3×3 matrix (a covariance) by its six entries, as the Frame and the wire carry it."""

from __future__ import annotations

import math

import numpy as np

SYM3 = ("xx", "yy", "zz", "xy", "xz", "yz")  # a symmetric 3×3 matrix by its six entries


# the entries of SYM3 (index arrays: numpy turns index tuples into arrays on every call)
_ROWS, _COLS = np.array((0, 1, 2, 0, 0, 1)), np.array((0, 1, 2, 1, 2, 2))
_PAIRS = tuple(zip(_ROWS.tolist(), _COLS.tolist(), strict=True))


def sym3_parts(m: np.ndarray) -> np.ndarray:
    """(xx, yy, zz, xy, xz, yz) of a symmetric 3×3 matrix."""
    return np.asarray(m, dtype=float)[_ROWS, _COLS]


def sym3_matrix(v: np.ndarray) -> np.ndarray:
    """The symmetric 3×3 matrix of its (xx, yy, zz, xy, xz, yz) entries."""
    xx, yy, zz, xy, xz, yz = (float(a) for a in v)
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def sym3_parts_of_rows(rows: list[list[float]]) -> np.ndarray:
    """`sym3_parts` of a 3×3 matrix given as nested lists of floats (`m.tolist()`)."""
    r0, r1, r2 = rows
    return np.array((r0[0], r1[1], r2[2], r0[1], r0[2], r1[2]))  # the order of SYM3


class SignedPermutationCongruence:
    """`sym3_parts(r @ m @ r.T)` for a fixed rotation r that is a signed permutation (each row
    one entry ±1, the others 0), as {Ic} → {I} is: entry (i, j) of the product is
    s_i·s_j·m[σ_i, σ_j], and numpy's matrix products give exactly that number whatever the
    order of their sums (a product by ±1 or 0 is exact, and x + ±0 = x for x ≠ 0) as long as m
    is finite and those entries are not zero. Otherwise — and for an r that is not a signed
    permutation — the matrix products themselves (their sign of zero, their nan)."""

    def __init__(self, r: np.ndarray):
        self.r = np.array(r, dtype=float)
        self.r.setflags(write=False)
        self.rt = self.r.T
        self._picks: tuple[tuple[int, int, float], ...] | None = None
        nonzero = [np.flatnonzero(row).tolist() for row in self.r]
        if all(len(nz) == 1 for nz in nonzero) and np.all(np.abs(self.r[self.r != 0]) == 1.0):
            sigma = [nz[0] for nz in nonzero]
            if sorted(sigma) == [0, 1, 2]:
                sign = [float(self.r[i, sigma[i]]) for i in range(3)]
                self._picks = tuple((sigma[i], sigma[j], sign[i] * sign[j]) for i, j in _PAIRS)

    def parts(self, m: np.ndarray) -> np.ndarray:
        """(xx, yy, zz, xy, xz, yz) of r·m·rᵀ for a 3×3 matrix m (float64)."""
        picks = self._picks
        if picks is not None:
            rows = m.tolist()
            r0, r1, r2 = rows
            if math.isfinite(sum(r0) + sum(r1) + sum(r2)):
                (
                    (i0, j0, s0),
                    (i1, j1, s1),
                    (i2, j2, s2),
                    (i3, j3, s3),
                    (i4, j4, s4),
                    (i5, j5, s5),
                ) = picks
                vals = (
                    s0 * rows[i0][j0],
                    s1 * rows[i1][j1],
                    s2 * rows[i2][j2],
                    s3 * rows[i3][j3],
                    s4 * rows[i4][j4],
                    s5 * rows[i5][j5],
                )
                if all(vals):
                    return np.array(vals)
        return sym3_parts(self.r @ m @ self.rt)
