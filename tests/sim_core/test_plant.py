"""The simulated rig's plant: its scalars read from the tick's state, its truth snapshot."""

from __future__ import annotations

import numpy as np

from sim_core.config import load_scenario
from sim_core.model import ModelParams
from sim_core.plant import Command, Plant
from sim_core.plant_step import FLAGS, STATE_FIELDS

SCENARIO = "scenarios/s3-competition-noisy.yaml"


def _plant() -> Plant:
    sc = load_scenario(SCENARIO)
    return Plant(sc, np.random.default_rng(0), ModelParams.from_scenario(sc), fast=False)


def test_the_scalars_are_the_tick_state_in_state_fields_order():
    plant = _plant()
    values = [float(k + 1) for k in range(len(STATE_FIELDS))]
    values[STATE_FIELDS.index("jammed")] = 0.0  # one flag off, one on
    plant._s[:] = values
    plant._read_state()
    for k, name in enumerate(STATE_FIELDS):
        got = getattr(plant, name)
        if name in FLAGS:
            assert got is (values[k] != 0.0), name
        else:
            assert type(got) is float and got == values[k], name


def test_the_snapshot_is_the_plant_now():
    plant = _plant()
    for _ in range(300):
        plant.step(Command(10.0, 1.0, True))
    snap = plant.snapshot()
    assert np.array_equal(snap.x, plant.x) and snap.x is not plant.x
    assert (snap.t_s, snap.p_hm_m, snap.l_drilled_m) == (plant.t, plant.p_hm, plant.l_drilled)
    assert snap.jammed is plant.jammed and snap.on_bottom is plant.on_bottom
    assert snap.motor_ready is (plant.motor_on_time >= plant.sc.rig.downhole_motor_spinup_s)
