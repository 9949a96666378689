"""Navigation: the hole direction at the bit from the attitude, the estimate's covariance."""

from __future__ import annotations

import numpy as np

from sim_core.frames import bit_direction_i
from sim_core.navigation import HoleDirection


def test_hole_direction_from_a_fixed_attitude_is_the_bit_direction():

    hd = HoleDirection()
    for _ in range(200):
        u = hd.update_attitude(0.4, 0.2, -0.1, 0.09, 1e-4)
    np.testing.assert_allclose(u, bit_direction_i(0.4, 0.2, -0.1, 0.09), atol=1e-3)
    assert hd.update_attitude(3.0, 0.0, 0.0, 0.09, 0.0) is not None  # no MD: unchanged
    np.testing.assert_allclose(hd.unit, u, atol=1e-15)
