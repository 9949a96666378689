"""The rig emulator: the simulated rig, run by the twin's own supervisor and controllers, served
in real time over a rig protocol — so links, classrooms and a team's own software can be tested
against drilltwin as a virtual rig over real sockets.

Each 0.1 s tick the emulator steps a `Twin` (sim_core.sources.SimulatedRig + the twin) and takes
the Frame's measurement fields (what the rig's sensors read at that tick). Those go out as the
protocol speaks: D-WIS signals for OPC UA and WITS0 (`mapping.SignalEncoder`), Measurement JSON
lines for the JSON link. The sample's time is the rig clock: `clock_origin + speed × (wall −
clock_origin)` at the tick (the origin defaults to the emulator's start, so at ×1 it is the wall
clock); an emulator restarted with the same origin goes on with the same clock, as a restarted
rig does, instead of going back to the wall clock.

Faults (`FAULTS`), in turn, one every `fault_every` samples sent (a dropout pauses the count):
- `dropout`: nothing is sent for `dropout_s` of wall time (the link must raise its stale alarm);
- `nan`: WOB reads NaN in one sample;  `out_of_range`: WOB reads −9999 kN (the EDR null value);
- `stuck`: every reading repeats the previous one for `stuck_samples` samples (time moves on);
- `duplicate`: a sample is sent twice;  `out_of_order`: two samples are sent swapped;
- `disconnect`: every client connection is dropped (OPC UA: the server restarts).
With `attitude: raw` in the mapping (`--raw-imu`) the downhole tool reports its raw
accelerometer and magnetometer instead of its angles (the simulated IMU's readings in the
physical IMU mode; in the thesis mode those of the measured attitude).
`truth_log` (JSON lines) records per sample what was sent, the fault, and the simulated truth.
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from server.riglink.faults import FaultPlan
from server.riglink.jsonlines import measurement_to_line
from server.riglink.mapping import RigMapping, SignalEncoder
from sim_core.config import Scenario
from sim_core.frames import body_axis_i, inclination_azimuth
from sim_core.sensors import Measurement, magnetic_reference_c, vectors_from_attitude
from sim_core.telemetry import MEASURED_FIELDS, Frame
from sim_core.twin import Twin

OUT_OF_RANGE_WOB_N = -9999.0e3  # −9999 kN, the value an EDR sends for "no reading"


def truth_fields(frame: Frame) -> dict[str, float] | None:
    """The simulated truth a link's reading is compared with (bit MD, WOB, tool-axis angles)."""
    tr = frame.truth
    if tr is None:
        return None

    def get(key: str, attr: str | None = None, index: int | None = None):
        if isinstance(tr, dict):
            return tr[key]
        v = getattr(tr, attr or key)
        return v if index is None else v[index]

    theta, psi = get("theta", "euler", 1), get("psi", "euler", 2)
    inc, az = inclination_azimuth(body_axis_i(theta, psi))
    return {
        "bit_md_m": min(get("p_hm_m"), get("l_drilled_m")),
        "wob_n": get("wob_n"),
        "inc_rad": inc,
        "az_rad": az,
    }


class RigEmulator:
    """Steps a Twin in real time × `speed` and publishes every sample through `publisher`."""

    def __init__(
        self,
        scenario: Scenario,
        publisher: Any,
        *,
        seed: int | None = None,
        speed: float = 1.0,
        faults: FaultPlan | None = None,
        mapping: RigMapping | None = None,
        truth_log: str | Path | None = None,
        dropout_s: float = 3.0,
        stuck_samples: int = 15,
        clock_origin: float | None = None,
    ):
        self.sc = scenario
        self.pub = publisher
        self.twin = Twin(scenario, seed=seed)
        self.speed = speed
        self.plan = faults or FaultPlan(())
        self.map = mapping or RigMapping()
        nz = scenario.noise
        self.mag_ref_c = magnetic_reference_c(nz.magnetic_dip_deg, nz.magnetic_declination_deg)
        self.encoder = SignalEncoder(self.map, scenario.rig.k_wc_n_m, self.mag_ref_c)
        self.truth_log = Path(truth_log) if truth_log else None
        self.dropout_s = dropout_s
        self.stuck_samples = stuck_samples
        self.clock_origin = clock_origin
        self.stop_event = asyncio.Event()
        self.counts: dict[str, int] = {}
        self._held: Any = None  # a sample held back for out_of_order
        self._last: Any = None  # the last sample sent (for duplicate)
        self._stuck: dict[str, float] | None = None
        self._stuck_left = 0
        self._quiet_until = 0.0
        self._frame_meas: Measurement | None = None  # the measurement of the tick being sent

    def _raw(self, m: dict[str, float]) -> tuple | None:
        """The tool's raw (acc g, mag unit field) readings of this tick for `attitude: raw`:
        the simulated IMU's own (physical IMU mode), else those of the measured attitude."""
        if self.map.attitude != "raw":
            return None
        meas = self._frame_meas
        if meas is not None and meas.acc_b is not None and meas.mag_b is not None:
            return meas.acc_b, meas.mag_b
        return vectors_from_attitude(m["imu_phi"], m["imu_theta"], m["imu_psi"], self.mag_ref_c)

    def _payload(self, utc: float, t_s: float, m: dict[str, float]):
        raw = self._raw(m)
        if getattr(self.pub, "kind", "signals") == "measurement":
            vec = {} if raw is None else {"acc_b": raw[0], "mag_b": raw[1]}
            meas = Measurement(t_s=t_s, **m, **vec)
            return ("line", measurement_to_line(meas, utc, angles=raw is None))
        return ("signals", utc, self.encoder.signals(t_s, m, raw))

    async def _send(self, payload) -> None:
        if payload[0] == "line":
            await self.pub.publish_line(payload[1])
        else:
            await self.pub.publish(payload[1], payload[2])

    def _content_fault(self, kind: str | None, m: dict[str, float]) -> dict[str, float]:
        if kind == "nan":
            m["wob_n"] = math.nan
        elif kind == "out_of_range":
            m["wob_n"] = OUT_OF_RANGE_WOB_N
        elif kind == "stuck":
            self._stuck, self._stuck_left = dict(m), self.stuck_samples
        if self._stuck_left > 0 and self._stuck is not None:
            self._stuck_left -= 1
            return dict(self._stuck)
        return m

    async def _sequence(self, kind: str | None, payload) -> None:
        now = time.monotonic()
        if kind == "dropout":
            self._quiet_until = now + self.dropout_s
        if kind == "disconnect":
            await self.pub.disconnect()
        if now < self._quiet_until:
            return
        if kind == "out_of_order":
            self._held = payload
            return
        await self._send(payload)
        if self._held is not None:
            held, self._held = self._held, None
            await self._send(held)
        if kind == "duplicate":
            if getattr(self.pub, "needs_change", False) and self._last is not None:
                await self._send(self._last)  # OPC UA notifies on change: the previous, then again
            await self._send(payload)
        self._last = payload

    async def run(
        self, on_ready: Callable[[], None] | None = None, duration_s: float | None = None
    ):
        meas0 = self.twin.meas  # a tick's Frame is made from the measurement before its step
        first = self.twin.step()  # the first tick builds what the loop needs: before serving
        await self.pub.start()
        if on_ready is not None:
            on_ready()
        log = self.truth_log.open("w") if self.truth_log else None
        now = time.time()
        origin = now if self.clock_origin is None else min(self.clock_origin, now)
        utc0 = origin + self.speed * (now - origin)  # the rig clock at this start
        wall0 = time.monotonic()
        k = 0  # samples so far
        n_sent = 0  # samples outside dropouts: the fault schedule's clock
        try:
            while not self.stop_event.is_set():
                if first is not None:
                    frame, first, self._frame_meas = first, None, meas0
                elif not self.twin.done:
                    self._frame_meas = self.twin.meas
                    frame = self.twin.step()
                else:
                    frame = self._idle_frame()
                due = wall0 + frame.t_s / self.speed
                delay = due - time.monotonic()
                if delay > 0:
                    try:
                        await asyncio.wait_for(self.stop_event.wait(), delay)
                        break
                    except TimeoutError:
                        pass
                if duration_s is not None and time.monotonic() - wall0 > duration_s:
                    break
                quiet = time.monotonic() < self._quiet_until
                kind = None if quiet else self.plan.at(n_sent)
                n_sent += 0 if quiet else 1
                if kind:
                    self.counts[kind] = self.counts.get(kind, 0) + 1
                m = self._content_fault(
                    kind, {f: float(getattr(frame, f)) for f in MEASURED_FIELDS}
                )
                utc = utc0 + frame.t_s
                payload = self._payload(utc, frame.t_s, m)
                await self._sequence(kind, payload)
                if log is not None:
                    rec = {"k": k, "utc_s": utc, "t_s": frame.t_s, "fault": kind, "sent": m}
                    rec["truth"] = truth_fields(frame)
                    if payload[0] == "signals":
                        rec["signals"] = payload[2]
                    raw = self._raw(m)
                    if raw is not None:  # the tool's raw readings (acc g, mag unit field)
                        rec["raw"] = [[float(x) for x in v] for v in raw]
                    log.write(json.dumps(rec, allow_nan=True) + "\n")
                    log.flush()
                k += 1
        finally:
            if log is not None:
                log.close()
            await self.pub.stop()

    def _idle_frame(self) -> Frame:
        """After the run ends the rig stands still: the last Frame, a tick later each time."""
        f = self.twin.last_frame
        self.twin.last_frame = dataclasses.replace(f, t_s=f.t_s + self.sc.dt_s)
        return self.twin.last_frame
