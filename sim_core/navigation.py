"""Where the bit is and where the hole points, from the estimate (and the truth in simulation).

The hole direction is an exponential memory of the bit's recent motion over TANGENT_MEMORY_M
of hole (vertical before the bit moves). All vectors in {I} (x north, y east, z down, m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_core.estimation import Estimate
from sim_core.frames import control_to_inertial
from sim_core.plant import PlantState

TANGENT_MEMORY_M = 0.003  # hole direction: exponential memory of the bit's recent motion


class HoleDirection:
    """Hole direction in {I} from the bit's recent motion: an exponential memory of the
    position increments over TANGENT_MEMORY_M of hole (vertical before the bit moves)."""

    def __init__(self) -> None:
        self.v = np.array([0.0, 0.0, 1.0]) * TANGENT_MEMORY_M
        self.last_i = np.zeros(3)

    def update(self, bit_i: np.ndarray) -> np.ndarray:
        """Feed the bit position now; returns the unit hole direction."""
        d = bit_i - self.last_i
        step = math.sqrt(float(d @ d))
        if step > 0.0:
            self.v = self.v * math.exp(-step / TANGENT_MEMORY_M) + d
            self.last_i = bit_i
        return self.unit

    @property
    def unit(self) -> np.ndarray:
        return self.v / math.sqrt(float(self.v @ self.v))


@dataclass(frozen=True, slots=True)
class Fix:
    """One tick's navigation: the estimated bit and hole direction, and the true ones."""

    bit_i: np.ndarray
    tangent_i: np.ndarray
    true_bit_i: np.ndarray | None = None
    true_tangent_i: np.ndarray | None = None


class Navigation:
    """Bit position and hole direction in {I}, estimated and (simulation) true."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.hole = HoleDirection()  # from the estimated bit
        self.true_hole = HoleDirection()  # from the true bit (simulation only)

    def update(self, est: Estimate, truth: PlantState | None) -> Fix:
        bit_i = control_to_inertial(est.x[0:3])
        tangent_i = self.hole.update(bit_i)
        if truth is None:
            return Fix(bit_i, tangent_i)
        true_bit = control_to_inertial(truth.x[0:3])
        return Fix(bit_i, tangent_i, true_bit, self.true_hole.update(true_bit))
