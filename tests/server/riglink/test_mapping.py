"""Rig signals ↔ Measurement: the emulator's encoding and the link's conversion invert each other."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.riglink.mapping import (
    MappingError,
    RigMapping,
    SampleConverter,
    SignalEncoder,
    load_mapping,
)

K_WC, K_HM = 1000.0, 1.2e-5


def _series(n: int, seed: int, rpm: float):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.1
    return [
        {
            "hm_pos_m": 0.02 + 1e-3 * k + rng.normal(0, 1e-4),
            "hm_rpm": 0.0,
            "td_rpm": rpm,
            "td_angle_rad": 0.0,
            "td_torque_nm": 0.2 + rng.normal(0, 0.01),
            "wob_n": max(0.0, 30.0 + rng.normal(0, 3.0)),
            "imu_phi": 0.3 + rpm * 2 * math.pi / 60 * t[k] + rng.normal(0, 0.01),
            "imu_theta": 0.1 + rng.normal(0, 0.01),
            "imu_psi": 0.05 + rng.normal(0, 0.01),
        }
        for k in range(n)
    ], t


@settings(max_examples=25, deadline=None)
@given(
    st.integers(0, 10_000),
    st.sampled_from([0.0, 10.0, 60.0, -30.0]),
    st.booleans(),
    st.floats(-5, 5),
)
def test_link_recovers_the_sensor_record(seed, rpm, with_hook, datum):
    mp = RigMapping(depth_datum_m=datum, block_position_at_tag_m=1.5)
    enc = SignalEncoder(mp, K_WC)
    conv = SampleConverter(mp, K_WC, K_HM)
    ms, t = _series(40, seed, rpm)
    for k, m in enumerate(ms):
        sig = enc.signals(t[k], m)
        if not with_hook:
            del sig["HookPosition"]  # bit depth and the load cell's compression give the string
        got = conv.to_measurement(1000.0 + t[k], sig)
        assert math.isclose(got.t_s, t[k], abs_tol=1e-9)
        assert math.isclose(got.hm_pos_m, m["hm_pos_m"], abs_tol=1e-9)
        assert got.wob_n == m["wob_n"] and got.td_rpm == rpm
        assert got.td_torque_nm == m["td_torque_nm"]
        # the roll comes back on the same turn: the top drive's rotation predicts it
        assert math.isclose(got.imu_phi, m["imu_phi"], abs_tol=1e-7)
        assert math.isclose(got.imu_theta, m["imu_theta"], abs_tol=1e-9)
        assert math.isclose(got.imu_psi, m["imu_psi"], abs_tol=1e-9)
        assert got.utc_s == 1000.0 + t[k]
        assert sig["BitDepth"] - datum <= m["hm_pos_m"] + 1e-12  # the bit is above the string end
        assert sig["HoleDepth"] >= sig["BitDepth"] - 1e-12
    # the top-drive angle is the integrated speed
    assert math.isclose(
        got.td_angle_rad, rpm * 2 * math.pi / 60 * t[-1], rel_tol=1e-9, abs_tol=1e-9
    )


def test_hoisting_speed_from_successive_positions():
    mp = RigMapping()
    conv = SampleConverter(mp, K_WC, K_HM)
    base = {"WOB": 0.0, "SurfaceRPM": 0.0, "SurfaceTorque": 0.0, "Inclination": 0.0, "Azimuth": 0.0}
    conv.to_measurement(0.0, {**base, "HookPosition": 0.0})
    m = conv.to_measurement(0.1, {**base, "HookPosition": -K_HM * 50 * 0.1})  # 50 RPM down
    assert math.isclose(m.hm_rpm, 50.0)


def test_rop_is_the_hole_depth_rate():
    enc = SignalEncoder(RigMapping(), K_WC)
    rate = 1.1e-4
    for k in range(30):
        m = {"hm_pos_m": 0.1 + rate * 0.1 * k, "td_rpm": 0.0, "td_torque_nm": 0.0, "wob_n": 0.0}
        sig = enc.signals(0.1 * k, {**m, "imu_phi": 0.0, "imu_theta": 0.0, "imu_psi": 0.0})
    assert math.isclose(sig["InstantaneousROP"], rate, rel_tol=1e-6)


def test_mapping_file_errors_name_the_field(tmp_path):
    bad = tmp_path / "m.yaml"
    bad.write_text("units: {WOB: degC}\n")
    with pytest.raises(MappingError, match="units.*WOB.*degC"):
        load_mapping(bad)
    bad.write_text("names: {WeightOnBit: WOB}\n")
    with pytest.raises(MappingError, match="unknown signal.*WeightOnBit"):
        load_mapping(bad)
    bad.write_text("stale_s: -1\n")
    with pytest.raises(MappingError, match="stale_s"):
        load_mapping(bad)
    with pytest.raises(MappingError, match="cannot read"):
        load_mapping(tmp_path / "missing.yaml")
    good = tmp_path / "ok.yaml"
    good.write_text("names: {WOB: WeightOnBitSurface}\nunits: {WOB: kDN}\ndepth_datum_m: 1.2\n")
    mp = load_mapping(good)
    assert mp.rig_name("WOB") == "WeightOnBitSurface" and mp.unit("WOB") == "kDN"
    assert mp.depth_datum_m == 1.2


ang = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(ang, st.floats(-1.2, 1.2), ang, st.sampled_from(["gravity", "magnetic"]))
def test_tool_face_round_trip(phi, theta, psi, kind):
    from server.riglink.mapping import attitude_from_tool_face, tool_faces
    from sim_core.frames import rot_ic_body

    inc, az, gtf, mtf = tool_faces(phi, theta, psi)
    face = gtf if kind == "gravity" else mtf
    if not math.isfinite(face) or inc < 1e-6 or inc > 1.5:
        return
    p2, t2, s2 = attitude_from_tool_face(inc, az, face, kind, phi_near=phi)
    np.testing.assert_allclose(rot_ic_body(p2, t2, s2), rot_ic_body(phi, theta, psi), atol=1e-8)
    assert abs(p2 - phi) < math.pi


def test_tool_faces_follow_the_twins_roll_convention():
    from server.riglink.mapping import tool_faces

    inc, az, gtf, mtf = tool_faces(0.7, 0.0, 0.0)  # vertical: no high side; magnetic = φ
    assert inc == 0.0 and math.isnan(gtf) and math.isclose(mtf, 0.7)
    inc, az, gtf, mtf = tool_faces(0.0, 0.2, 0.0)  # tilted north, bent north: the high side
    assert math.isclose(inc, 0.2) and math.isclose(gtf, 0.0, abs_tol=1e-9)
    _, _, gtf, _ = tool_faces(math.pi / 2, 0.2, 0.0)  # bent east: right of the high side
    assert math.isclose(gtf, math.pi / 2, abs_tol=1e-9)
