"""Where the bit is and where the hole points, from the estimate (and the truth in simulation).

The hole direction at the bit (`HoleDirection`) is an exponential memory, over
TANGENT_MEMORY_M of new hole, of the direction the bit drilled each step. By default
(`EstimatorConfig.hole_direction = "attitude"`) that is the bit direction R·Ry(α)·e1 of the
attitude the step started from (forward Euler, as the model drills), weighted by the step's MD
increment: the filter's attitude for the estimate, the true attitude and the true increment for
the truth — the direction the model drills in, free of the
position noise of the bit's own increments (the plant's position process noise moves the true
bit by ~30 % of a step every tick). "bit_motion" uses the bit's position increments instead.
`position_direction_cov` gives the covariance of the estimated (bit position, hole direction),
6×6 in {I}, first order from the filter's covariance. All vectors in {I} (x north, y east,
z down, m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_core.estimation import Estimate
from sim_core.frames import R_I_IC, bit_direction_i
from sim_core.guidance import position_direction_cov as _cov
from sim_core.model import ParamStore
from sim_core.plant import PlantState

TANGENT_MEMORY_M = 0.003  # hole direction: exponential memory over this much new hole


class HoleDirection:
    """Hole direction at the bit in {I}: an exponential memory, over TANGENT_MEMORY_M of new
    hole, of the direction the bit drilled each step (vertical before the bit moves).

    `update_attitude` feeds the bit direction of an attitude (φ, θ, ψ in {Ic}) with the step's
    MD increment; `update` feeds a bit position and uses its increment.
    """

    def __init__(self, memory_m: float = TANGENT_MEMORY_M) -> None:
        self.memory = memory_m
        self.v = np.array([0.0, 0.0, 1.0]) * memory_m
        self.last_i = np.zeros(3)
        self._unit = self._normalised()

    def update(self, bit_i: np.ndarray) -> np.ndarray:
        """Feed the bit position now; returns the unit hole direction."""
        d = bit_i - self.last_i
        step = math.sqrt(float(d @ d))
        if step > 0.0:
            self.v = self.v * math.exp(-step / self.memory) + d
            self.last_i = bit_i
            self._unit = self._normalised()
        return self._unit

    def update_attitude(
        self, phi: float, theta: float, psi: float, alpha_rad: float, md_increment_m: float
    ) -> np.ndarray:
        """Feed the attitude ({Ic}, rad) and the MD drilled this step (m); returns the unit
        (the same array until the hole grows: do not modify it)."""
        if md_increment_m > 0.0:
            d = bit_direction_i(phi, theta, psi, alpha_rad)
            self.v = self.v * math.exp(-md_increment_m / self.memory) + md_increment_m * d
            self._unit = self._normalised()
        return self._unit

    def _normalised(self) -> np.ndarray:
        return self.v / math.sqrt(float(self.v @ self.v))

    @property
    def unit(self) -> np.ndarray:
        return self._unit


@dataclass(frozen=True, slots=True)
class Fix:
    """One tick's navigation: the estimated bit and hole direction, and the true ones."""

    bit_i: np.ndarray
    tangent_i: np.ndarray
    true_bit_i: np.ndarray | None = None
    true_tangent_i: np.ndarray | None = None


class Navigation:
    """Bit position and hole direction in {I}, estimated and (simulation) true."""

    def __init__(self, store: ParamStore | None = None, mode: str = "attitude") -> None:
        self.store = store
        self.mode = mode if store is not None else "bit_motion"
        self.reset()

    def reset(self) -> None:
        self.hole = HoleDirection()  # from the estimate
        self.true_hole = HoleDirection()  # from the truth (simulation only)
        # the step drilled along the attitude it started from (forward Euler, as the model)
        self._md, self._att = 0.0, (0.0, 0.0, 0.0)
        self._true_md, self._true_att = 0.0, (0.0, 0.0, 0.0)

    def update(self, est: Estimate, truth: PlantState | None) -> Fix:
        x = est.x
        bit_i = np.array([-x[2], x[1], x[0]])  # frames.control_to_inertial
        if self.mode == "attitude":
            alpha = self.store.params.alpha_rad
            tangent_i = self.hole.update_attitude(*self._att, alpha, est.md_m - self._md)
            self._md, self._att = est.md_m, (x[3], x[4], x[5])
        else:
            tangent_i = self.hole.update(bit_i)
        if truth is None:
            return Fix(bit_i, tangent_i)
        tx = truth.x
        true_bit = np.array([-tx[2], tx[1], tx[0]])
        if self.mode == "attitude":
            alpha = self.store.params.alpha_rad
            inc = truth.l_drilled_m - self._true_md
            true_t = self.true_hole.update_attitude(*self._true_att, alpha, inc)
            self._true_md, self._true_att = truth.l_drilled_m, (tx[3], tx[4], tx[5])
        else:
            true_t = self.true_hole.update(true_bit)
        return Fix(bit_i, tangent_i, true_bit, true_t)


def position_direction_cov(est: Estimate, alpha_rad: float) -> np.ndarray | None:
    """6×6 covariance of the estimate's (bit position, hole direction) in {I} (None without a
    full covariance): the position block and the bit direction's, to first order."""
    if est.p is None:
        return None
    return _cov(est.p, est.x[3:6], alpha_rad, R_I_IC)
