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
from dataclasses import FrozenInstanceError

import numpy as np

from sim_core.estimation import Estimate
from sim_core.frames import R_I_IC, bit_direction_i_xyz, control_to_inertial_xyz, norm
from sim_core.guidance import position_direction_cov as _cov
from sim_core.model import ParamStore
from sim_core.plant import PlantState

TANGENT_MEMORY_M = 0.003  # hole direction: exponential memory over this much new hole


class HoleDirection:
    """Hole direction at the bit in {I}: an exponential memory, over TANGENT_MEMORY_M of new
    hole, of the direction the bit drilled each step (vertical before the bit moves).

    `update_attitude` feeds the bit direction of an attitude (φ, θ, ψ in {Ic}) with the step's
    MD increment; `update` feeds a bit position and uses its increment. The memory is three
    floats (elementwise scalar math, the same numbers as numpy's: the loop calls this twice a
    tick); its unit vector is worked out when first read after the hole grew.
    """

    def __init__(self, memory_m: float = TANGENT_MEMORY_M) -> None:
        self.memory = memory_m
        self._v = (0.0, 0.0, memory_m)
        self._last = (0.0, 0.0, 0.0)
        self._unit: np.ndarray | None = None

    @property
    def v(self) -> np.ndarray:
        """The memory (3,) in {I}, m (its direction is the hole's)."""
        return np.array(self._v)

    @property
    def memory_i(self) -> tuple[float, float, float]:
        """The memory in {I} as three floats, m (`unit_of` gives its direction)."""
        return self._v

    @property
    def last_i(self) -> np.ndarray:
        """The last bit position fed to `update` (3,) in {I}, m."""
        return np.array(self._last)

    def update(self, bit_i: np.ndarray) -> np.ndarray:
        """Feed the bit position now; returns the unit hole direction."""
        d = bit_i - self.last_i
        step = norm(d)
        if step > 0.0:
            e = math.exp(-step / self.memory)
            vx, vy, vz = self._v
            dx, dy, dz = d.tolist()
            self._v = (vx * e + dx, vy * e + dy, vz * e + dz)
            self._last = tuple(float(c) for c in bit_i)
            self._unit = None
        return self.unit

    def update_attitude(
        self, phi: float, theta: float, psi: float, alpha_rad: float, md_increment_m: float
    ) -> np.ndarray:
        """Feed the attitude ({Ic}, rad) and the MD drilled this step (m); returns the unit
        (the same array until the hole grows: do not modify it)."""
        self.feed_attitude(phi, theta, psi, alpha_rad, md_increment_m)
        return self.unit

    def feed_attitude(
        self, phi: float, theta: float, psi: float, alpha_rad: float, md_increment_m: float
    ) -> None:
        """`update_attitude` without working out the unit (for a direction seldom read)."""
        if md_increment_m > 0.0:
            dx, dy, dz = bit_direction_i_xyz(phi, theta, psi, alpha_rad)
            e = math.exp(-md_increment_m / self.memory)
            vx, vy, vz = self._v
            inc = md_increment_m
            self._v = (vx * e + inc * dx, vy * e + inc * dy, vz * e + inc * dz)
            self._unit = None

    @property
    def unit(self) -> np.ndarray:
        """The unit hole direction (3,) in {I} (shared until the hole grows: read-only use)."""
        if self._unit is None:
            self._unit = unit_of(self._v)
        return self._unit


def unit_of(memory_i: tuple[float, float, float]) -> np.ndarray:
    """The unit vector (3,) along a hole-direction memory (three floats in {I})."""
    v = np.array(memory_i)
    return v / norm(v)  # numpy's dot (its rounding), as the memory always had


class Fix:
    """One tick's navigation, read-only: the estimated bit and hole direction, and the true
    ones (simulation; None beside a real rig). All in {I}, m (directions unit).

    A hole direction may be given as its hole's memory (three floats, `HoleDirection.memory_i`)
    rather than as the unit vector: it is then worked out on first read (`unit_of`; most
    ticks nobody reads the estimated one, the true one only the rig-floor guidance).
    """

    __slots__ = ("bit_i", "true_bit_i", "_tangent", "_true_tangent")

    bit_i: np.ndarray
    true_bit_i: np.ndarray | None

    def __init__(
        self,
        bit_i: np.ndarray,
        tangent_i: np.ndarray | tuple[float, float, float],
        true_bit_i: np.ndarray | None = None,
        true_tangent_i: np.ndarray | tuple[float, float, float] | None = None,
    ) -> None:
        put = object.__setattr__
        put(self, "bit_i", bit_i)
        put(self, "true_bit_i", true_bit_i)
        put(self, "_tangent", tangent_i)
        put(self, "_true_tangent", true_tangent_i)

    @property
    def tangent_i(self) -> np.ndarray:
        """The estimated hole direction (3,) in {I}."""
        t = self._tangent
        if type(t) is tuple:  # a memory not yet worked out
            t = unit_of(t)
            object.__setattr__(self, "_tangent", t)
        return t

    @property
    def true_tangent_i(self) -> np.ndarray | None:
        """The true hole direction (3,) in {I}, None without a truth."""
        t = self._true_tangent
        if type(t) is tuple:
            t = unit_of(t)
            object.__setattr__(self, "_true_tangent", t)
        return t

    def __setattr__(self, name: str, value: object) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    def __reduce__(self) -> tuple:
        # copies and pickles without the __setattr__ above
        return (Fix, (self.bit_i, self.tangent_i, self.true_bit_i, self.true_tangent_i))

    def __repr__(self) -> str:
        return (
            f"Fix(bit_i={self.bit_i!r}, tangent_i={self.tangent_i!r}, "
            f"true_bit_i={self.true_bit_i!r}, true_tangent_i={self.true_tangent_i!r})"
        )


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
        x0, x1, x2, phi, theta, psi = est.x[0:6].tolist()
        bit_i = np.array(control_to_inertial_xyz(x0, x1, x2))
        attitude = self.mode == "attitude"
        if attitude:
            alpha = self.store.params.alpha_rad
            self.hole.feed_attitude(*self._att, alpha, est.md_m - self._md)
            self._md, self._att = est.md_m, (phi, theta, psi)
            # the directions are worked out when read (`Fix`): the estimated one by the
            # steering every reference period, the true one by the rig-floor guidance
            tangent_i = self.hole.memory_i
        else:
            tangent_i = self.hole.update(bit_i)
        if truth is None:
            return Fix(bit_i, tangent_i)
        t0, t1, t2, t_phi, t_theta, t_psi = truth.x[0:6].tolist()
        true_bit = np.array(control_to_inertial_xyz(t0, t1, t2))
        if not attitude:
            return Fix(bit_i, tangent_i, true_bit, self.true_hole.update(true_bit))
        inc = truth.l_drilled_m - self._true_md
        self.true_hole.feed_attitude(*self._true_att, alpha, inc)
        self._true_md, self._true_att = truth.l_drilled_m, (t_phi, t_theta, t_psi)
        return Fix(bit_i, tangent_i, true_bit, self.true_hole.memory_i)


def position_direction_cov(est: Estimate, alpha_rad: float) -> np.ndarray | None:
    """6×6 covariance of the estimate's (bit position, hole direction) in {I} (None without a
    full covariance): the position block and the bit direction's, to first order."""
    if est.p is None:
        return None
    return _cov(est.p, est.x[3:6], alpha_rad, R_I_IC)
