"""WITS0 from a serial port (pyserial), here a pseudo-terminal standing in for the EDR's cable."""

from __future__ import annotations

import os
import time

import pytest

from server.riglink.mapping import RigMapping
from server.riglink.wits0 import Wits0Codec, Wits0Link

pytest.importorskip("serial")


def test_wits0_over_a_serial_port():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    link = Wits0Link(f"serial://{path}?baud=115200", k_wc_n_m=1000.0, k_hm_m_s_per_rpm=1.2e-5)
    link.start(wait_s=5)
    try:
        codec = Wits0Codec(RigMapping())
        t0 = time.time()
        for k in range(5):
            v = {
                "BitDepth": 0.1 + 0.001 * k,
                "WOB": 30.0,
                "SurfaceRPM": 60.0,
                "SurfaceTorque": 0.2,
                "Inclination": 0.05,
                "Azimuth": 1.0,
                "MagneticToolFace": 0.3,
            }
            for frame in codec.encode(t0 + 0.1 * k, v):
                os.write(master, frame)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and link.status().accepted < 5:
            time.sleep(0.05)
        st = link.status()
        assert st.connected and st.accepted == 5 and st.rejected == 0
        assert link.latest().rig["BitDepth"] == pytest.approx(0.104)
    finally:
        link.stop()
        os.close(master)
        os.close(slave)
