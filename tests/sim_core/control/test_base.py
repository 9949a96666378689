"""The controllers' context: what a controller may read this tick."""

from __future__ import annotations

import dataclasses

import numpy as np

from sim_core.control.base import ControlContext
from sim_core.navigation import Fix, unit_of


def test_the_context_reads_the_bit_and_the_hole_direction_through_the_fix():
    memory = (0.001, 0.0, 0.002)
    fix = Fix(np.array([0.1, 0.0, 0.3]), memory)
    fields = {f.name: None for f in dataclasses.fields(ControlContext)}
    ctx = ControlContext(**{**fields, "fix": fix})
    assert ctx.bit_i is fix.bit_i
    assert np.array_equal(ctx.tangent_i, unit_of(memory)) and ctx.tangent_i is fix.tangent_i
