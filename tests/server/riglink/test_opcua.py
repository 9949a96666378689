"""The OPC UA link maps by D-WIS name and unit, never by node ID, and writes only with control."""

from __future__ import annotations

import asyncio
import math
import threading
import time

import pytest

from server.riglink.link import RefusedAction
from server.riglink.mapping import MappingError, RigMapping
from server.riglink.opcua import OpcUaLink, OpcUaRigServer
from server.riglink.testing import free_port
from sim_core.plant import Command

VALUES = {
    "BitDepth": 0.25,
    "HoleDepth": 0.25,
    "HookPosition": -0.26,
    "InstantaneousROP": 1.1e-4,
    "HookLoad": 170.0,
    "WOB": 30.0,
    "SurfaceTorque": 0.2,
    "SurfaceRPM": 60.0,
    "Inclination": 0.1,
    "Azimuth": 0.4,
    "ToolFace": 1.0,
    "MagneticToolFace": 1.3,
}


class ServerThread:
    """An OPC UA rig server on its own loop in a thread, publishing a slowly moving sample."""

    def __init__(self, **layout):
        self.srv = OpcUaRigServer(RigMapping(), port=free_port(), **layout)
        self.stop_ev = threading.Event()
        self.ready = threading.Event()
        self.setpoints: dict[str, float] = {}
        self.th = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)

    async def _main(self):
        await self.srv.start()
        self.ready.set()
        t0, k = time.time(), 0
        try:
            while not self.stop_ev.is_set():
                k += 1
                v = dict(VALUES, WOB=30.0 + 0.01 * k, BitDepth=0.25 + 1e-5 * k)
                await self.srv.publish(t0 + 0.1 * k, v)
                self.setpoints = await self.srv.read_setpoints()
                await asyncio.sleep(0.05)
        finally:
            await self.srv.stop()

    def __enter__(self):
        self.th.start()
        assert self.ready.wait(30)
        return self

    def __exit__(self, *exc):
        self.stop_ev.set()
        self.th.join(10)


def _link(srv, **kw) -> OpcUaLink:
    return OpcUaLink(srv.srv.url, k_wc_n_m=1000.0, k_hm_m_s_per_rpm=1.2e-5, **kw)


def test_maps_by_name_with_other_ids_namespace_and_decoys():
    with ServerThread(numeric_ids=True, namespace_offset=3, decoys=True) as s:
        link = _link(s)
        link.start(wait_s=15)
        try:
            m = link.reset(wait_s=10)
            st = link.status()
            assert "ns=5;i=" in st.mapped["WOB"]  # numeric ID in namespace 5, found by its name
            assert st.mapped["WOB"].startswith("/DrillingRig/Surface/WOB")  # not the decoy
            assert (
                "Simulator" not in st.mapped["BitDepth"]
                and "Simulator" not in st.mapped["SurfaceRPM"]
            )
            assert 30.0 < m.wob_n < 40.0  # kN on the wire → N
            assert m.td_rpm == 60.0
            rig = m.rig
            assert math.isclose(rig["Inclination"], 0.1, rel_tol=1e-9)  # deg on the wire → rad
            assert st.rejected == 0
        finally:
            link.stop()


def test_a_missing_required_signal_is_a_clear_start_up_error():
    with ServerThread(omit=("BitDepth",)) as s:
        link = _link(s)
        with pytest.raises(MappingError, match="BitDepth: no node named 'BitDepth'"):
            link.start(wait_s=15)


def test_a_decoy_alone_is_not_taken_for_the_signal():
    # WOB omitted from the rig; the only node called WOB is a temperature
    with ServerThread(omit=("WOB",), decoys=True) as s:
        link = _link(s)
        with pytest.raises(MappingError, match=r"WOB: no node named 'WOB'.*unit degC"):
            link.start(wait_s=15)


def test_a_renamed_signal_maps_through_the_mapping_file():
    mp = RigMapping(names={"WOB": "WeightOnBit"})
    srv_layout = ServerThread()
    srv_layout.srv = OpcUaRigServer(mp, port=free_port())
    with srv_layout as s:
        with pytest.raises(MappingError, match="WOB"):
            _link(s).start(wait_s=15)  # the default names do not find it
        link = OpcUaLink(s.srv.url, mp, k_wc_n_m=1000.0, k_hm_m_s_per_rpm=1.2e-5)
        link.start(wait_s=15)
        try:
            assert "/WeightOnBit" in link.status().mapped["WOB"]
            assert link.reset(wait_s=10).wob_n > 0
        finally:
            link.stop()


def test_control_needs_writable_setpoints_at_start_up():
    # the set-point nodes report the rig's own commands: read-only
    with (
        ServerThread() as s,
        pytest.raises(MappingError, match="SurfaceRPMSetPoint: .* is not writable"),
    ):
        _link(s, control=True).start(wait_s=15)


def test_read_only_unless_control():
    with ServerThread(control=True) as s:
        link = _link(s)
        link.start(wait_s=15)
        try:
            link.reset(wait_s=10)
            link.step(Command(td_rpm=42.0, hm_rpm=10.0))
            with pytest.raises(RefusedAction, match="read-only"):
                link.command(Command(td_rpm=42.0))
            with pytest.raises(RefusedAction, match="jam"):
                link.jam()
            assert link.truth() is None
            time.sleep(0.5)
            assert s.setpoints["SurfaceRPMSetPoint"] == 0.0  # nothing was written
        finally:
            link.stop()
        ctl = _link(s, control=True)
        ctl.start(wait_s=15)
        try:
            ctl.reset(wait_s=10)
            ctl.step(Command(td_rpm=42.0, hm_rpm=10.0))
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline and s.setpoints.get("SurfaceRPMSetPoint") != 42.0:
                time.sleep(0.05)
            assert s.setpoints["SurfaceRPMSetPoint"] == 42.0
            assert math.isclose(s.setpoints["TopOfStringVelocitySetPoint"], 10.0 * 1.2e-5)
        finally:
            ctl.stop()
