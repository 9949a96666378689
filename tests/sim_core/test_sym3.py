"""A symmetric 3×3 matrix by its six entries, and back."""

from __future__ import annotations

import numpy as np

from sim_core.sym3 import SYM3, sym3_matrix, sym3_parts


def test_parts_and_matrix_round_trip_in_the_named_order():
    a = np.arange(9.0).reshape(3, 3)
    m = a @ a.T
    parts = sym3_parts(m)
    assert dict(zip(SYM3, parts, strict=True)) == {
        "xx": m[0, 0],
        "yy": m[1, 1],
        "zz": m[2, 2],
        "xy": m[0, 1],
        "xz": m[0, 2],
        "yz": m[1, 2],
    }
    np.testing.assert_array_equal(sym3_matrix(parts), m)
