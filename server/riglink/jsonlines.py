"""JSON lines in the twin's own Measurement schema, over WebSocket or UDP (a team's rig computer).

One JSON object per line (a WebSocket message or a UDP datagram may carry several lines): the
fields of `sim_core.sensors.Measurement` — SI units, angles in rad, motor speeds in RPM, the IMU
attitude as Euler angles of the body in {Ic} — with `t_s` the rig's clock in seconds (any origin
that only moves forward, e.g. UNIX time; the link re-bases it to the first sample). A value may be
null (a sensor without a reading); such a sample is rejected and counted like a NaN. The JSON
Schema is generated from the dataclass (`measurement_schema()`, served at /api/schema).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import json
import math
from typing import Any
from urllib.parse import urlparse

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from server.riglink.link import RigLink
from server.riglink.mapping import RigMeasurement
from sim_core.sensors import Measurement

TWO_PI = 2.0 * math.pi
_NOTES = {
    "t_s": "rig clock, s (any origin that only moves forward, e.g. UNIX time)",
    "hm_pos_m": "hoisting-motor (string) position, m, measured depth below the tag point, down +",
    "hm_rpm": "hoisting-motor speed, RPM",
    "td_rpm": "top-drive speed, RPM",
    "td_angle_rad": "top-drive angle, rad (not wrapped)",
    "td_torque_nm": "top-drive torque, N·m",
    "wob_n": "weight on bit (load cell), N",
    "imu_phi": "IMU roll φ of the body in {Ic}, rad (continuous, not wrapped); null with acc_b "
    "and mag_b given: the twin computes φ, θ, ψ from them",
    "imu_theta": "IMU pitch θ of the body in {Ic}, rad (null: from acc_b and mag_b)",
    "imu_psi": "IMU yaw ψ of the body in {Ic}, rad (null: from acc_b and mag_b)",
    "acc_b": "accelerometer, body frame, g (physical IMU mode)",
    "mag_b": "magnetometer, body frame, unit field (physical IMU mode)",
    "gyro_b": "gyro, body frame, rad/s (physical IMU mode)",
}
# plausible ranges (SI); a value outside is rejected
RANGES: dict[str, tuple[float, float]] = {
    "hm_pos_m": (-100.0, 20000.0),
    "hm_rpm": (-1e4, 1e4),
    "td_rpm": (-1000.0, 1000.0),
    "td_angle_rad": (-1e9, 1e9),
    "td_torque_nm": (-1e5, 1e5),
    "wob_n": (-1e6, 1e6),
    "imu_phi": (-1e9, 1e9),
    "imu_theta": (-TWO_PI, TWO_PI),
    "imu_psi": (-TWO_PI, TWO_PI),
}
FIELDS = [f for f in dataclasses.fields(Measurement)]
SCALARS = tuple(f.name for f in FIELDS if f.type == "float" and f.name != "t_s")
VECTORS = tuple(f.name for f in FIELDS if f.type.startswith("np.ndarray"))
IMU_ANGLES = ("imu_phi", "imu_theta", "imu_psi")


def _wire_model() -> type[BaseModel]:
    fields: dict[str, Any] = {}
    for f in FIELDS:
        desc = _NOTES.get(f.name)
        if f.name == "t_s":
            fields[f.name] = (float, Field(..., description=desc))
        elif f.type == "float":
            fields[f.name] = (float | None, Field(..., description=desc))
        elif f.type.startswith("np.ndarray"):
            vec = list[float | None]
            fields[f.name] = (vec | None, Field(None, min_length=3, max_length=3, description=desc))
        else:  # a new Measurement field of a type the wire does not know: fail loudly
            raise TypeError(f"Measurement.{f.name}: no wire type for {f.type}")
    model = create_model(
        "MeasurementWire",
        __doc__="One sample of every sensor of the rig (sim_core.sensors.Measurement) as JSON.",
        **fields,
    )
    model.model_config = ConfigDict(extra="forbid")
    model.model_rebuild(force=True)
    return model


MeasurementWire = _wire_model()


def measurement_schema() -> dict:
    """JSON Schema of one JSON line (generated from the Measurement dataclass)."""
    return MeasurementWire.model_json_schema()


def measurement_to_line(m: Measurement, t_rig: float, angles: bool = True) -> str:
    """A Measurement → one JSON line (no newline), `t_s` = rig clock; NaN written as NaN.
    `angles=False`: the IMU angles null (a tool that reports raw acc_b and mag_b only)."""
    d: dict[str, Any] = {"t_s": t_rig}
    for name in SCALARS:
        d[name] = None if not angles and name in IMU_ANGLES else float(getattr(m, name))
    for name in VECTORS:
        v = getattr(m, name)
        d[name] = None if v is None else [float(x) for x in np.asarray(v).ravel()]
    return json.dumps(d, allow_nan=True)


def parse_line(line: str) -> tuple[float, dict[str, float], dict[str, Any]]:
    """One JSON line → (rig time, scalar values with None as nan, the rest). ValueError if bad."""
    try:
        w = MeasurementWire.model_validate(json.loads(line))
    except (ValueError, ValidationError) as exc:
        raise ValueError(str(exc).splitlines()[0]) from None
    values = {n: (math.nan if getattr(w, n) is None else float(getattr(w, n))) for n in SCALARS}
    rest = {n: getattr(w, n) for n in VECTORS}
    return w.t_s, values, rest


class JsonLink(RigLink):
    """JSON lines from `ws://host:port/path` (client) or `udp://host:port` (listens there)."""

    def __init__(self, url: str, mapping=None, **kw):
        super().__init__(url, mapping, **kw)
        self.protocol = "json-udp" if url.startswith("udp://") else "json-ws"
        self._rest: dict[str, Any] = {}
        self._t0: float | None = None
        self._phi = 0.0  # the last roll computed from raw vectors, rad

    def _make_gate(self):
        from server.riglink.status import SampleGate

        m = self.map
        return SampleGate(
            ranges=RANGES,
            required=SCALARS,
            stuck_signals=("imu_theta", "imu_psi", "td_torque_nm"),
            stuck_samples=m.stuck_samples,
            stale_s=m.stale_s,
            lost_s=m.lost_s,
            clock=self.clock,
        )

    def _lines(self, text: str) -> None:
        for line in text.splitlines():
            if not line.strip():
                continue
            try:
                t_rig, values, rest = parse_line(line)
            except ValueError:
                self.gate.unparsable("unparsable")
                continue
            self._rest = rest
            self._raw_attitude(values, rest)
            self._accept(t_rig, values)

    def _raw_attitude(self, values: dict[str, float], rest: dict[str, Any]) -> None:
        """IMU angles null, acc_b and mag_b given: the angles from the vectors (TRIAD, as the
        simulated IMU), φ next to the last one. Left nan (rejected) when they give none."""
        if not all(math.isnan(values[n]) for n in IMU_ANGLES):
            return
        acc, mag = rest.get("acc_b"), rest.get("mag_b")
        if acc is None or mag is None or None in acc or None in mag:
            return
        try:
            got = self.converter.raw_attitude(np.array(acc, float), np.array(mag, float), self._phi)
        except ValueError:
            return
        values.update(zip(IMU_ANGLES, got, strict=True))
        self._phi = got[0]

    def _convert(self, t_rig: float, values: dict[str, float]) -> RigMeasurement:
        if self._t0 is None:
            self._t0 = t_rig
        vec = {
            n: None if self._rest.get(n) is None else np.array(self._rest[n], float)
            for n in VECTORS
        }
        return RigMeasurement(t_s=t_rig - self._t0, **values, **vec, utc_s=t_rig)

    async def _session(self) -> None:
        if self.protocol == "json-udp":
            await self._udp_session()
            return
        from websockets.asyncio.client import connect

        async with connect(self.url, open_timeout=5.0, max_size=2**20) as ws:
            self._connected({n: n for n in SCALARS})
            while True:
                msg = await asyncio.wait_for(ws.recv(), self.map.lost_s)
                self._lines(msg if isinstance(msg, str) else msg.decode("utf-8", "replace"))

    async def _udp_session(self) -> None:
        u = urlparse(self.url)
        loop = asyncio.get_running_loop()
        link = self

        class Proto(asyncio.DatagramProtocol):
            def datagram_received(self, data, addr):
                link._lines(data.decode("utf-8", "replace"))

        transport, _ = await loop.create_datagram_endpoint(
            Proto, local_addr=(u.hostname or "0.0.0.0", u.port or 0)
        )
        self.udp_port = transport.get_extra_info("sockname")[1]
        self._connected({n: n for n in SCALARS})
        try:
            while True:
                await asyncio.sleep(3600)
        finally:
            transport.close()


class JsonWsServer:
    """The emulator's JSON-lines WebSocket server: every client gets every line."""

    kind = "measurement"

    def __init__(self, host: str = "127.0.0.1", port: int = 0, udp_target: str | None = None):
        self.host, self.port = host, port
        self.clients: set = set()
        self.server = None
        self.udp_target = udp_target
        self.udp = None

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}/"

    async def start(self) -> None:
        from websockets.asyncio.server import serve

        self.server = await serve(self._client, self.host, self.port)
        self.port = next(iter(self.server.sockets)).getsockname()[1]
        if self.udp_target:
            host, _, port = self.udp_target.rpartition(":")
            loop = asyncio.get_running_loop()
            self.udp, _ = await loop.create_datagram_endpoint(
                asyncio.DatagramProtocol, remote_addr=(host, int(port))
            )

    async def _client(self, ws) -> None:
        self.clients.add(ws)
        try:
            await ws.wait_closed()
        finally:
            self.clients.discard(ws)

    async def publish_line(self, line: str) -> None:
        for ws in list(self.clients):
            with contextlib.suppress(Exception):
                await ws.send(line)
        if self.udp is not None:
            with contextlib.suppress(OSError):
                self.udp.sendto((line + "\n").encode())

    async def disconnect(self) -> None:
        for ws in list(self.clients):
            with contextlib.suppress(Exception):
                await ws.close()

    async def stop(self) -> None:
        await self.disconnect()
        if self.server is not None:
            self.server.close()
            with contextlib.suppress(Exception):
                await self.server.wait_closed()
        if self.udp is not None:
            self.udp.close()
