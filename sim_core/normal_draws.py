"""Standard normal draws of a generator, taken in order from blocks drawn ahead.

numpy's `Generator.standard_normal(n)` gives the same numbers as n draws of one, so a block
drawn ahead and taken a few at a time is the same sequence as the draws made one call at a
time, without a generator call each tick. (`normal(0, σ)` is 0 + σ·z of the same z.)
"""

from __future__ import annotations

import numpy as np

BLOCK = 3072


class NormalDraws:
    """The standard normals of `rng` in order: `take(n)` as floats, or `ahead(n)` as an array (or
    `ahead_floats(n)` as a list) and the index of the next unused one (for a kernel that takes
    them; `advance` moves past them)."""

    def __init__(self, rng: np.random.Generator, block: int = BLOCK) -> None:
        self.rng = rng
        self.block = block
        self.values = np.zeros(0)
        self._list: list[float] = []
        self.k = 0

    def ahead(self, n: int) -> tuple[np.ndarray, int]:
        """At least `n` draws from index k on: (the array, k)."""
        if self.k + n > len(self.values):
            self.values = np.concatenate(
                [self.values[self.k :], self.rng.standard_normal(self.block)]
            )
            self._list = self.values.tolist()
            self.k = 0
        return self.values, self.k

    def ahead_floats(self, n: int) -> tuple[list[float], int]:
        """As `ahead`, the draws as a list of floats (which plain Python indexes faster)."""
        _, k = self.ahead(n)
        return self._list, k

    def advance(self, k: int) -> None:
        """The draws before index `k` are used."""
        self.k = k

    def take(self, n: int) -> list[float]:
        """The next `n` draws as floats."""
        _, k = self.ahead(n)
        self.k = k + n
        return self._list[k : k + n]
