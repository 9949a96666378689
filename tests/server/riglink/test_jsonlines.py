"""JSON lines in the Measurement schema: generated from the dataclass, parsed strictly."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from server.riglink.jsonlines import measurement_schema, measurement_to_line, parse_line
from sim_core.sensors import Measurement


def _m(**kw) -> Measurement:
    base = dict(
        t_s=0.0,
        hm_pos_m=0.1,
        hm_rpm=1.0,
        td_rpm=60.0,
        td_angle_rad=3.0,
        td_torque_nm=0.2,
        wob_n=30.0,
        imu_phi=3.1,
        imu_theta=0.1,
        imu_psi=0.05,
    )
    return Measurement(**{**base, **kw})


def test_schema_has_every_measurement_field():
    schema = measurement_schema()
    assert set(schema["properties"]) == {f.name for f in dataclasses.fields(Measurement)}
    assert "t_s" in schema["required"] and "wob_n" in schema["required"]
    assert "N" in schema["properties"]["wob_n"]["description"]


def test_round_trip_and_nan():
    m = _m(acc_b=np.array([1.0, 0.0, 0.0]))
    t, values, rest = parse_line(measurement_to_line(m, 1.8e9))
    assert t == 1.8e9 and values["wob_n"] == 30.0 and rest["acc_b"] == [1.0, 0.0, 0.0]
    _, values, _ = parse_line(measurement_to_line(_m(wob_n=math.nan), 1.0))
    assert math.isnan(values["wob_n"])  # the gate rejects it, the parser keeps it
    _, values, _ = parse_line(
        '{"t_s": 1, "hm_pos_m": 0, "hm_rpm": 0, "td_rpm": 0, "td_angle_rad": 0, '
        '"td_torque_nm": 0, "wob_n": null, "imu_phi": 0, "imu_theta": 0, "imu_psi": 0}'
    )
    assert math.isnan(values["wob_n"])


@pytest.mark.parametrize(
    "line",
    [
        "not json",
        "[1, 2]",
        '{"t_s": 1}',
        '{"t_s": "x", "wob_n": 1}',
        measurement_to_line(_m(), 1.0).replace('"wob_n"', '"wob"'),
    ],
)
def test_bad_lines_raise_value_error(line):
    with pytest.raises(ValueError):
        parse_line(line)
