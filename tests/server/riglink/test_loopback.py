"""Every link against `drilltwin emulate-rig` in another process, over real loopback sockets.

For each protocol: the samples received agree with what the emulator sent (to the wire's
precision) and with its simulated truth (within the sensor noise); killing the emulator raises
the stale alarm within 3 s while the link keeps answering; a restarted emulator is reconnected
within 10 s; each fault kind is flagged and counted.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from server.riglink.connect import open_link
from server.riglink.testing import EmulatorProcess, free_port, read_truth_log
from sim_core.config import load_scenario
from sim_core.frames import body_axis_i, inclination_azimuth, wrap_to_pi
from sim_core.plant import Command
from sim_core.twin import Twin
from tests.conftest import SCENARIOS

PROTOCOLS = ["wits0", "opcua", "json"]
SPEED = "2"  # 20 samples/s
pytestmark = pytest.mark.slow


def _scenario():
    return load_scenario(SCENARIOS / "s3-competition-noisy.yaml")


def wait_until(fn, timeout: float, every: float = 0.02):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if fn():
            return time.monotonic() - t0
        time.sleep(every)
    return None


def _truth_log(path) -> dict[float, dict]:
    out = {}
    for rec in read_truth_log(path):
        out[round(rec["utc_s"], 3)] = rec
    return out


def _listen(link, seconds: float) -> list:
    """Every sample the link accepts over `seconds` of wall time."""
    got = []
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        got += link.poll()
        time.sleep(0.05)
    return got


def _matched(got: list, log) -> list[tuple]:
    """(sample, the emulator's record of it) for each sample found in its truth log."""
    truth = _truth_log(log)
    return [(m, rec) for m in got if (rec := truth.get(round(m.utc_s, 3))) is not None]


def _bit_depth(m, k_wc: float) -> float:
    rig = getattr(m, "rig", None)
    if rig:
        return rig["BitDepth"]
    return m.hm_pos_m - max(0.0, m.wob_n) / k_wc


def _tilt_tolerance(sc) -> float:
    """How far the IMU's tool-axis inclination may be from the truth: bias plus 4σ of noise on
    each of the three gravity components (thesis IMU), small angles."""
    nz = sc.noise
    return math.sqrt(3.0) * (abs(nz.acc_bias) + 4.0 * nz.acc_noise) + 1e-6


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_link_mirrors_the_emulator_and_survives_a_restart(protocol, tmp_path):
    sc = _scenario()
    log = tmp_path / "truth.jsonl"
    with EmulatorProcess(protocol, "--speed", SPEED, truth_log=log) as emu:
        link = open_link(emu.url, sc)
        link.start(wait_s=15)
        try:
            link.reset(wait_s=15)
            got = _listen(link, 4.0)
            matched = _matched(got, log)
            for m, rec in matched:
                sent = rec["sent"]
                # what was sent comes back, to the wire's precision
                for f in ("hm_pos_m", "wob_n", "td_rpm", "td_torque_nm", "imu_theta", "imu_psi"):
                    assert getattr(m, f) == pytest.approx(sent[f], abs=1e-6), f
                assert abs(wrap_to_pi(m.imu_phi - sent["imu_phi"])) < 1e-6
                # and it agrees with the simulated truth within the sensor noise
                tr = rec["truth"]
                assert _bit_depth(m, sc.rig.k_wc_n_m) == pytest.approx(tr["bit_md_m"], abs=1e-6)
                assert m.wob_n == pytest.approx(tr["wob_n"], abs=4 * sc.noise.wob_noise_n + 1e-6)
                inc, _ = inclination_azimuth(body_axis_i(m.imu_theta, m.imu_psi))
                assert abs(inc - tr["inc_rad"]) < _tilt_tolerance(sc)
            assert len(matched) >= 50, (
                f"only {len(matched)} of {len(got)} samples matched the emulator's log"
            )
            st = link.status()
            assert st.connected and not st.stale and st.rejected == 0 and st.dropped == 0
            assert 15.0 < st.rate_hz < 25.0

            # the twin runs on the link as its Source
            twin = Twin(sc, source=link)
            frames = [twin.step() for _ in range(10)]
            assert all(f.truth is None for f in frames)

            emu.kill()
            dt_stale = wait_until(lambda: link.status().stale, 5.0)
            assert dt_stale is not None and dt_stale <= 3.0, dt_stale
            t0 = time.perf_counter()
            m = link.step(Command())  # answers at once with the last sample, never blocks
            assert time.perf_counter() - t0 < 0.05 and m is not None
            n0 = link.status().accepted
            emu.start()
            dt_back = wait_until(
                lambda: link.status().connected and link.status().accepted > n0 + 2, 15.0
            )
            assert dt_back is not None and dt_back <= 10.0, dt_back
            assert not link.status().stale
        finally:
            link.stop()


WOB_KEY = {"wits0": "WOB", "opcua": "WOB", "json": "wob_n"}


@pytest.mark.parametrize("protocol", PROTOCOLS)
def test_each_fault_kind_is_flagged_and_counted(protocol):
    sc = _scenario()
    faults = ["nan", "out_of_range", "stuck", "duplicate", "out_of_order", "disconnect", "dropout"]
    args = ["--speed", SPEED, "--fault", *faults, "--fault-every", "40"]
    with EmulatorProcess(protocol, *args) as emu:
        link = open_link(emu.url, sc)
        link.start(wait_s=15)
        try:
            wob = WOB_KEY[protocol]
            want = {
                f"nan:{wob}": "nan",
                f"out_of_range:{wob}": "out_of_range",
                "duplicate": "duplicate",
                "time_backwards": "out_of_order",
                "dropout": "dropout",
                "disconnect": "disconnect",
            }

            def seen() -> bool:
                c = link.status().counts
                stuck = any(k.startswith("stuck:") for k in c)
                return stuck and all(c.get(k, 0) >= 1 for k in want)

            assert wait_until(seen, 60.0, every=0.1) is not None, str(link.status().counts)
            st = link.status()
            assert st.rejected >= 2 and st.dropped >= 2 and st.reconnects >= 1
            n0 = st.accepted
            assert wait_until(lambda: link.status().accepted > n0 + 5, 10.0) is not None
            # every rejected sample is accounted for by a reason
            c = st.counts
            assert st.rejected == sum(
                v
                for k, v in c.items()
                if k.split(":")[0] in ("nan", "out_of_range", "missing", "unparsable")
            )
            assert st.dropped == c.get("duplicate", 0) + c.get("time_backwards", 0)
        finally:
            link.stop()


def test_json_over_udp():
    sc = _scenario()
    port = free_port()
    link = open_link(f"udp://127.0.0.1:{port}", sc)
    link.start(wait_s=5)
    try:
        with EmulatorProcess("json", "--speed", SPEED, "--udp", f"127.0.0.1:{port}"):
            link.reset(wait_s=15)
            time.sleep(1.5)
            got = link.poll()
            assert len(got) >= 20
            t = np.array([m.t_s for m in got])
            assert np.all(np.diff(t) > 0)
            st = link.status()
            assert st.protocol == "json-udp" and st.rejected == 0 and st.accepted >= 20
    finally:
        link.stop()


@pytest.mark.parametrize("protocol", ["opcua", "json"])
def test_a_tool_reporting_raw_accelerometer_and_magnetometer(protocol, tmp_path):
    """`emulate-rig --raw-imu` serves the physical IMU's raw vectors instead of the angles
    (OPC UA: no Inclination/Azimuth/tool-face nodes at all); the link maps them (OPC UA by
    name with `attitude: raw`, JSON by field), computes the attitude as the simulated IMU does
    (TRIAD) — the very angles the emulator's twin measured — and hands the vectors on."""
    from server.riglink.mapping import RigMapping

    sc = load_scenario(SCENARIOS / "s3-physical-imu.yaml")
    log = tmp_path / "truth.jsonl"
    args = ["--speed", SPEED, "--scenario", str(SCENARIOS / "s3-physical-imu.yaml"), "--raw-imu"]
    with EmulatorProcess(protocol, *args, truth_log=log) as emu:
        mapping = RigMapping(attitude="raw") if protocol == "opcua" else None
        link = open_link(emu.url, sc, mapping)
        link.start(wait_s=15)
        try:
            link.reset(wait_s=15)
            got = _listen(link, 4.0)
            matched = _matched(got, log)
            for m, rec in matched:
                sent = rec["sent"]
                if protocol == "opcua":
                    assert (
                        "Inclination" not in rec["signals"] and "AccelerometerX" in rec["signals"]
                    )
                acc, mag = (np.array(v) for v in rec["raw"])  # what the emulator's IMU read
                assert np.allclose(m.acc_b, acc, rtol=0, atol=1e-9)  # in g
                if protocol == "opcua":  # in nT on the wire: scaled to a unit field
                    mag = mag / np.linalg.norm(mag)
                assert np.allclose(m.mag_b, mag, rtol=0, atol=1e-9)
                assert m.imu_theta == pytest.approx(sent["imu_theta"], abs=1e-6)
                assert m.imu_psi == pytest.approx(sent["imu_psi"], abs=1e-6)
                assert abs(wrap_to_pi(m.imu_phi - sent["imu_phi"])) < 1e-6
                inc, _ = inclination_azimuth(body_axis_i(m.imu_theta, m.imu_psi))
                assert abs(inc - rec["truth"]["inc_rad"]) < _tilt_tolerance(sc)
            assert len(matched) >= 30, f"only {len(matched)} of {len(got)} samples matched"
            st = link.status()
            assert st.rejected == 0 and st.dropped == 0
            twin = Twin(sc, source=link)  # the twin's EKF runs on them
            frames = [twin.step() for _ in range(10)]
            assert all(f.truth is None and math.isfinite(f.est_inc_rad) for f in frames)
        finally:
            link.stop()


def test_opcua_raw_mapping_names_a_missing_raw_signal():
    """A rig mapped `attitude: raw` that lacks a magnetometer axis: a clear start-up error."""
    from server.riglink.mapping import MappingError, RigMapping
    from server.riglink.opcua import NodeInfo, resolve

    mapping = RigMapping(attitude="raw")
    names = ["BitDepth", "WOB", "SurfaceRPM", "SurfaceTorque", "AccelerometerX"]
    names += ["AccelerometerY", "AccelerometerZ", "MagnetometerX", "MagnetometerY"]
    units = {"BitDepth": "m", "WOB": "kN", "SurfaceRPM": "rpm", "SurfaceTorque": "kN.m"}
    catalog = [
        NodeInfo(
            path=f"Rig/{n}",
            name=n,
            node=None,
            unit=units.get(n, "nT" if "Mag" in n else "g"),
            readable=True,
            writable=False,
            numeric=True,
        )
        for n in names
    ]
    with pytest.raises(MappingError, match="MagnetometerZ"):
        resolve(catalog, mapping, control=False)
