"""The base of every rig link: a Source of Measurements fed by its own I/O thread.

A link runs its protocol on an asyncio loop in its own thread: it connects, maps the rig's
signals, receives samples, passes each through the `SampleGate`, converts it to a Measurement and
hands it to the twin through a lock-guarded queue (drop-oldest when full). When the connection
fails it reconnects by itself with a capped exponential backoff. Nothing here blocks the caller
beyond the start-up wait, and nothing raised on the I/O thread reaches it: errors become status.

As a Source (sim_core.sources): `reset()` waits (once, at start-up) for the first sample;
`step(command)` returns the newest Measurement without waiting and, only with control enabled,
sends the command's set-points; `truth()` is None; rig-floor actions that only make sense in
simulation (`jam`) are refused with a reason.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import threading
import time
from collections import deque
from collections.abc import Callable

from server.riglink.mapping import MappingError, RigMapping, SampleConverter
from server.riglink.signals import SIGNALS
from server.riglink.status import LinkStatus, SampleGate
from sim_core.plant import Command
from sim_core.playback import ActionRefused
from sim_core.sensors import Measurement

log = logging.getLogger("drilltwin.riglink")

BACKOFF_START_S = 0.25
BACKOFF_MAX_S = 2.0
QUEUE_CAP = 10_000


class LinkError(RuntimeError):
    """The link cannot start (no sample in time, a bad URL)."""


class RefusedAction(ActionRefused):
    """A rig-floor action that does not apply to a connected rig; the message says why."""


class RigLink:
    """Base class; a protocol implements `_session()` (connect, receive until the link drops)."""

    protocol = "?"

    def __init__(
        self,
        url: str,
        mapping: RigMapping | None = None,
        *,
        k_wc_n_m: float = 1000.0,
        k_hm_m_s_per_rpm: float = 1.0,
        mag_ref_c=None,
        control: bool = False,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.url = url
        self.map = mapping or RigMapping()
        self.control = control
        self.clock = clock
        self.gate = self._make_gate()
        self.converter = SampleConverter(self.map, k_wc_n_m, k_hm_m_s_per_rpm, mag_ref_c)
        self.k_hm = k_hm_m_s_per_rpm
        self._queue: deque[Measurement] = deque(maxlen=QUEUE_CAP)
        self._qlock = threading.Lock()
        self._latest: Measurement | None = None
        self._first = threading.Event()
        self._started = threading.Event()
        self._fatal: BaseException | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.connected = False
        self.reconnects = 0
        self.sessions = 0
        self.last_error: str | None = None
        self.mapped: dict[str, str] = {}
        self.listeners: list[Callable[[Measurement], None]] = []  # called on the I/O thread
        self._llock = threading.Lock()  # a listener added never misses a sample nor hears one twice

    def _make_gate(self) -> SampleGate:
        m = self.map
        names = [n for n in SIGNALS if not SIGNALS[n].setpoint]
        return SampleGate(
            ranges={n: m.range(n) for n in names},
            required=m.required_signals(),
            stuck_signals=tuple(m.stuck_signals),
            stuck_samples=m.stuck_samples,
            stale_s=m.stale_s,
            lost_s=m.lost_s,
            clock=self.clock,
        )

    # ------------------------------------------------------------------ lifecycle
    def start(self, wait_s: float = 5.0) -> RigLink:
        """Start the I/O thread; wait up to `wait_s` for the first connection to map the rig.

        A mapping error (a required signal missing) raises MappingError here; a rig that does not
        answer within `wait_s` is not an error (the link keeps trying; see `status()`).
        """
        if self._thread is not None:
            return self
        self._thread = threading.Thread(target=self._thread_main, name=f"riglink-{self.protocol}")
        self._thread.daemon = True
        self._thread.start()
        self._started.wait(wait_s)
        if self._fatal is not None:
            self.stop()
            raise self._fatal
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the I/O thread (idempotent)."""
        self._stop.set()
        loop = self._loop
        if loop is not None and not loop.is_closed():
            with contextlib.suppress(RuntimeError):
                loop.call_soon_threadsafe(lambda: None)
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)

    def __enter__(self) -> RigLink:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _thread_main(self) -> None:
        try:
            asyncio.run(self._run())
        except BaseException as exc:  # never let the I/O thread die silently
            log.exception("rig link thread failed")
            self.last_error = f"{type(exc).__name__}: {exc}"
            self._started.set()

    async def _run(self) -> None:
        self._loop = asyncio.get_running_loop()
        backoff = BACKOFF_START_S
        while not self._stop.is_set():
            try:
                await self._watch_stop(self._session())
                backoff = BACKOFF_START_S
            except MappingError as exc:
                self.last_error = str(exc)
                if self.sessions == 0:
                    self._fatal = exc
                    self._started.set()
                    return
                log.warning("rig mapping failed after reconnect: %s", exc)
            except Exception as exc:  # the rig went away, refused, timed out, sent rubbish
                self.last_error = f"{type(exc).__name__}: {exc}"
            if self.connected:
                self.gate.note("disconnect")
            self.connected = False
            if self._stop.is_set():
                break
            await self._sleep(backoff)
            backoff = min(BACKOFF_MAX_S, backoff * 2.0)
            self.reconnects += 1

    async def _watch_stop(self, coro) -> None:
        task = asyncio.ensure_future(coro)
        while not task.done():
            if self._stop.is_set():
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task
                return
            await asyncio.wait({task}, timeout=0.1)
        task.result()

    async def _sleep(self, s: float) -> None:
        end = time.monotonic() + s
        while not self._stop.is_set() and time.monotonic() < end:
            await asyncio.sleep(min(0.05, end - time.monotonic()))

    # ------------------------------------------------------------------ for protocols
    async def _session(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _connected(self, mapped: dict[str, str] | None = None) -> None:
        """The protocol connected and mapped the rig."""
        self.connected = True
        self.sessions += 1
        self.last_error = None
        if mapped is not None:
            self.mapped = mapped
        self._started.set()

    def _accept(self, t_rig: float, values: dict[str, float]) -> Measurement | None:
        """Gate one sample (rig time s, SI values by name); queue its Measurement if accepted."""
        if self.gate.check(t_rig, values) is not None:
            return None
        m = self._convert(t_rig, values)
        with self._llock:  # the newest sample and its delivery change together (add_listener)
            with self._qlock:
                if len(self._queue) == self._queue.maxlen:
                    self.gate.note("overflow")
                self._queue.append(m)
                self._latest = m
            self._first.set()
            for fn in self.listeners:
                try:
                    fn(m)
                except Exception:  # a listener must not kill the link
                    log.exception("rig link listener failed")
        return m

    def add_listener(
        self,
        fn: Callable[[Measurement], None],
        first: Callable[[], list[Measurement]] | None = None,
    ) -> None:
        """Call `fn` with every sample accepted from now on; `first()` (if given) lists the
        samples `fn` gets before them — taken while no sample is delivered, so a sample is in
        that list or heard afterwards, never both and never neither."""
        with self._llock:
            for m in first() if first is not None else ():
                fn(m)
            self.listeners.append(fn)

    def _convert(self, t_rig: float, values: dict[str, float]) -> Measurement:
        return self.converter.to_measurement(t_rig, values)

    async def _send_setpoints(self, setpoints: dict[str, float]) -> None:
        """Write set-points to the rig (protocols that can); only called with control enabled."""

    # ------------------------------------------------------------------ for the twin
    def poll(self) -> list[Measurement]:
        """Every Measurement accepted since the last poll, oldest first (never waits)."""
        with self._qlock:
            out = list(self._queue)
            self._queue.clear()
        return out

    def latest(self) -> Measurement | None:
        with self._qlock:
            return self._latest

    def status(self) -> LinkStatus:
        return self.gate.status(
            url=self.url,
            protocol=self.protocol,
            connected=self.connected,
            control=self.control,
            reconnects=self.reconnects,
            last_error=self.last_error,
            mapped=dict(self.mapped),
        )

    # Source protocol ----------------------------------------------------------
    def wait_first_sample(self, wait_s: float = 10.0) -> None:
        """Start the link if needed and wait up to `wait_s` for its first sample (start-up only);
        LinkError if none came."""
        if self._thread is None:
            self.start()
        if not self._first.wait(wait_s):
            raise LinkError(
                f"{self.url}: no sample from the rig within {wait_s:.0f} s"
                + (f" ({self.last_error})" if self.last_error else "")
            )

    def reset(self, seed: int | None = None, wait_s: float = 10.0) -> Measurement:
        """The newest sample; waits up to `wait_s` for the first one (start-up only)."""
        self.wait_first_sample(wait_s)
        self.poll()
        m = self.latest()
        assert m is not None
        return m

    def step(self, command: Command) -> Measurement:
        """Send the command (control only), return the newest Measurement without waiting."""
        if self.control:
            self.command(command)
        self.poll()
        m = self.latest()
        if m is None:
            raise LinkError(f"{self.url}: no sample from the rig yet")
        return m

    def command(self, command: Command) -> None:
        """Queue the set-points of a command for the I/O thread (control enabled only)."""
        if not self.control:
            raise RefusedAction("the link is read-only (control is not enabled)")
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        sp = {
            "SurfaceRPMSetPoint": command.td_rpm,
            "TopOfStringVelocitySetPoint": command.hm_rpm * self.k_hm,
        }
        with contextlib.suppress(RuntimeError):
            asyncio.run_coroutine_threadsafe(self._send_setpoints(sp), loop)

    def truth(self) -> None:
        return None

    def jam(self) -> None:
        raise RefusedAction("jam drilling is a simulation action; a connected rig cannot be jammed")

    def set_params(self, params) -> None:
        """Model parameters do not change a connected rig (the twin keeps its own)."""
