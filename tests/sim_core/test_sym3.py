"""A symmetric 3×3 matrix by its six entries, and back."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_core.frames import R_I_IC
from sim_core.sym3 import (
    SYM3,
    SignedPermutationCongruence,
    sym3_matrix,
    sym3_parts,
    sym3_parts_of_rows,
)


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


# ----------------------------------------------------------------------------- fast forms
_FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 5e-324]),
)
_MATRICES = st.lists(_FLOATS, min_size=9, max_size=9).map(lambda v: np.array(v).reshape(3, 3))


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a, dtype=float).tobytes()


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
@settings(max_examples=400, deadline=None)
@given(_MATRICES)
def test_signed_permutation_congruence_is_the_matrix_products_bit_for_bit(m):
    """For {Ic} → {I}: the same bits as the numpy expression, for any matrix (zeros of either
    sign, inf and nan included: those take the products themselves)."""
    fast = SignedPermutationCongruence(R_I_IC).parts(m)
    assert _bits(fast) == _bits(sym3_parts(R_I_IC @ m @ R_I_IC.T))


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
@settings(max_examples=200, deadline=None)
@given(
    _MATRICES,
    st.permutations([0, 1, 2]),
    st.lists(st.sampled_from([1.0, -1.0]), min_size=3, max_size=3),
)
def test_congruence_by_any_signed_permutation_is_the_matrix_products(m, sigma, signs):
    r = np.zeros((3, 3))
    for i, (j, s) in enumerate(zip(sigma, signs, strict=True)):
        r[i, j] = s
    assert _bits(SignedPermutationCongruence(r).parts(m)) == _bits(sym3_parts(r @ m @ r.T))


def test_the_rotation_to_inertial_is_read_as_a_signed_permutation():
    assert SignedPermutationCongruence(R_I_IC)._picks is not None


def test_congruence_by_another_rotation_takes_the_products():
    c, s = np.cos(0.3), np.sin(0.3)
    r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    m = np.arange(9.0).reshape(3, 3) + np.eye(3)
    assert _bits(SignedPermutationCongruence(r).parts(m)) == _bits(sym3_parts(r @ m @ r.T))


@given(_MATRICES)
def test_parts_of_rows_are_sym3_parts(m):
    assert _bits(sym3_parts_of_rows(m.tolist())) == _bits(sym3_parts(m))
