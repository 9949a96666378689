"""A live Session: one twin stepped in its own thread at real time × speed, watched by many.

Only the session thread touches the twin. Everything else (REST handlers, Viser GUI callbacks)
submits an action and gets a Future back; the thread drains the actions between ticks, so an
action always sees a consistent twin. Apart from stepping it and the rig-floor actions, the
session reads only what the run emits: its Frames (into a `RunRecorder`, which builds the
paths, transitions, survey and summary) and its `RunInfo`; the read-outs other threads call
(`status`, `health`) return values the session thread published. Anything a request can get
wrong is answered with an ActionResult carrying an HTTP status and a message; nothing a request
sends can stop the thread.

Pacing: each loop iteration (1/feed_hz s) adds wall time × speed to a debt of simulated time and
steps ticks while the debt covers one, within a CPU budget per iteration. What the budget cannot
cover is dropped, not carried: the run then goes slower than asked, `achieved_speed` says by how
much and `behind` raises an alarm, but the feed and the GUI keep their rate.

Mirror mode (`link=`): the twin runs on a connected rig's samples (`riglink.MirrorSource`), one
tick per dt of the rig's clock, as many as the rig's samples cover (nothing when the rig is
silent: the link's status raises the stale and lost alarms). Nothing simulated: no truth, the
scenario's injected events are off, jam, bent-angle changes and speed are refused with the
reason; targets, controller, path and scenario changes start a new run on the same rig.

New runs (a reset, other targets, scenario, controller or path method, the loop's next run, a
start after a run ended) are built off the session thread (`server.builds`): the run under way
keeps stepping and the feed keeps publishing, the status says what is `building`, a newer request
supersedes an older one, and a build that fails is answered with the reason (`build_error`).

Recording (`record_dir=`): each run goes to its own SQLite file (`server.recording`) as its Frames
arrive, with every sample the rig link accepted. The recorder writes on its own thread; while it
is more than `store.BEHIND_S` behind, the session steps no further ticks (the run goes slower,
`status.recorder` and the `recording_behind` alarm say so), so nothing is lost to a slow disk.

The live feed: after each iteration that changed anything, the whole current state (LiveState)
is serialised once and handed to the FeedHub, which copies it into every subscriber's bounded
drop-oldest queue on the web server's event loop (a slow display never slows the simulation).
"""

from __future__ import annotations

import asyncio
import bisect
import concurrent.futures
import contextlib
import json
import logging
import math
import queue
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from server import alarms as alarm_rules
from server.builds import BuildCancelled, BuildRequest, Builds
from server.schema import SCHEMA_VERSION, frame_to_wire, guidance_to_wire, jsonable
from sim_core.config import Scenario, updated_scenario
from sim_core.planning import dls_for_bent_angle
from sim_core.playback import ActionRefused, FramePlayer
from sim_core.record import RunRecorder, RunResult
from sim_core.supervisor import DRILLING_MODES, Mode
from sim_core.telemetry import Frame
from sim_core.twin import Twin

log = logging.getLogger("drilltwin.session")

SPEED_MIN, SPEED_MAX = 1.0, 200.0
HISTORY_CAP = 200_000  # frames kept for GET /api/frames (a whole S3 run is ~7,800)
RECENT_TRANSITIONS = 8
SCENE_POLL_S = 0.5  # the scene's periodic work (a plan's candidate paths), running or not


Builder = Callable[[Scenario, "int | None", Callable[[], bool]], "Twin | FramePlayer"]


@dataclass
class ActionResult:
    ok: bool
    code: int  # HTTP status the REST layer answers with
    message: str
    data: Any = None  # read-outs (summary, ...)


def ok(message: str) -> ActionResult:
    return ActionResult(True, 200, message)


def conflict(message: str) -> ActionResult:
    return ActionResult(False, 409, message)


def invalid(message: str) -> ActionResult:
    return ActionResult(False, 422, message)


def mirror_scenario(sc: Scenario) -> Scenario:
    """The scenario a mirrored run uses: no injected events (nothing is simulated)."""
    return sc if not sc.events else sc.model_copy(update={"events": []})


def _checkpoint(cancelled: Callable[[], bool]) -> Callable[[], None]:
    """A Twin build checkpoint that abandons the build once `cancelled()` is true."""

    def check() -> None:
        if cancelled():
            raise BuildCancelled

    return check


def _resolve(fut: concurrent.futures.Future, res: ActionResult) -> None:
    if not fut.done():
        with contextlib.suppress(concurrent.futures.InvalidStateError):
            fut.set_result(res)


# ----------------------------------------------------------------------------- feed fan-out
class Subscriber:
    """One live-feed client: a bounded queue that drops its oldest item when full."""

    def __init__(self, maxsize: int):
        self.queue: asyncio.Queue[tuple[int, str]] = asyncio.Queue(maxsize)
        self.dropped = 0

    def put(self, item: tuple[int, str]) -> None:
        if self.queue.full():
            self.queue.get_nowait()
            self.dropped += 1
        self.queue.put_nowait(item)


class FeedHub:
    """Fans each published state out to the subscribers, on the web server's event loop."""

    def __init__(self, maxsize: int = 64):
        self.maxsize = maxsize
        self.loop: asyncio.AbstractEventLoop | None = None
        self.subscribers: set[Subscriber] = set()
        self.dropped_total = 0

    def bind(self, loop: asyncio.AbstractEventLoop | None) -> None:
        self.loop = loop

    def subscribe(self) -> Subscriber:
        sub = Subscriber(self.maxsize)
        self.subscribers.add(sub)
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        self.subscribers.discard(sub)
        self.dropped_total += sub.dropped

    def publish(self, seq: int, payload: str) -> None:
        """Thread-safe: schedule one fan-out of `payload` on the loop (no-op without a loop)."""
        loop = self.loop
        if loop is None or loop.is_closed():
            return
        with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
            loop.call_soon_threadsafe(self._fanout, (seq, payload))

    def _fanout(self, item: tuple[int, str]) -> None:
        for sub in list(self.subscribers):
            sub.put(item)


# ----------------------------------------------------------------------------- the session
class Session:
    """Owns one twin and the thread that steps it; see the module docstring."""

    def __init__(
        self,
        scenario: Scenario,
        *,
        speed: float = 10.0,
        demo: bool = False,
        loop: bool = False,
        feed_hz: float = 20.0,
        autostart: bool = True,
        loop_hold_s: float = 3.0,
        step_budget: float = 0.75,
        runner: Twin | FramePlayer | None = None,
        link=None,
        record_dir: str | Path | None = None,
        builder: Builder | None = None,
    ):
        """`runner`: what the session steps — by default a Twin of `scenario`; a FramePlayer
        plays a recorded run through the same display. `link`: a started rig link (mirror mode);
        `record_dir`: record each run there (see the module docstring). `builder(scenario,
        seed, cancelled)`: what builds a new run's Twin off the session thread (by default
        `Twin`; `cancelled()` turns true when a newer request supersedes the build)."""
        if not SPEED_MIN <= speed <= SPEED_MAX:
            raise ValueError(f"speed: {speed} is outside {SPEED_MIN:.0f} to {SPEED_MAX:.0f}")
        self.link = link
        self.mirror_source = None
        self.record_dir = Path(record_dir) if record_dir is not None else None
        self.recorder = None
        if link is not None:
            scenario = mirror_scenario(scenario)
            speed = 1.0  # the rig's own clock
        self.sc = scenario
        self.speed = float(speed)
        self.demo = demo
        self.loop = loop
        self.feed_hz = feed_hz
        self.loop_hold_s = loop_hold_s
        self.step_budget = step_budget
        self.hub = FeedHub()
        self.scene = None  # set by attach_scene; called from the session thread only
        self.scene_errors = 0
        self._last_scene_poll = 0.0
        self._builder: Builder = builder or (
            lambda sc, seed, cancelled: self._make_runner(sc, seed, _checkpoint(cancelled))
        )
        self._builds = Builds(
            self._deliver_build,
            ActionResult,
            self._build_changed,
            discard=lambda built: self._discard(built[1]),
        )
        self._build_dirty = False
        self.twin: Twin | FramePlayer = self._make_runner(scenario) if runner is None else runner
        self.run_id = 0
        self.state = "running" if autostart else "idle"
        self.error: str | None = None
        self.seq = 0
        self.latest_pair: tuple[int, str] = (0, "null")
        self.latest: dict = {}
        self.started_wall = time.time()
        self._actions: queue.Queue = queue.Queue()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._hist_lock = threading.Lock()
        self._status: dict = {}
        self._new_run_state()
        self._publish()

    # ------------------------------------------------------------------ run bookkeeping
    def _new_run_state(self) -> None:
        with self._hist_lock:
            self._frames: list[Frame] = []
            self._times: list[float] = []
        self.record = RunRecorder(self.twin.info)
        self._start_recording()
        self._alpha_rad = self.twin.info.bent_angle_rad
        self._safety_reason: str | None = None
        self._jam_pending = False
        self._debt = 0.0
        self._run_wall = 0.0
        self._speed_samples: deque[tuple[float, float]] = deque()
        self.achieved_speed = 0.0
        self.behind = False
        self._finished_at: float | None = None
        self._next_run_asked = False  # the loop asked for its next run (once per run)
        self._last_frame_wall = time.time()

    def _make_runner(
        self, sc: Scenario, seed: int | None = None, checkpoint: Callable[[], None] | None = None
    ) -> Twin:
        """A Twin of `sc`: on the simulated rig, or in mirror mode on the connected rig;
        `checkpoint` (see Twin) abandons a build that was superseded."""
        if self.link is None:
            return Twin(sc, seed=seed, checkpoint=checkpoint)
        from server.riglink.mirror import MirrorSource

        source = MirrorSource(self.link, sc.dt_s, keep_backlog=self.record_dir is not None)
        try:
            twin = Twin(mirror_scenario(sc), source=source, seed=seed, checkpoint=checkpoint)
        except BaseException:
            source.close()
            raise
        return twin

    def _start_recording(self) -> None:
        """Close the last run's recording; open this run's (record_dir only)."""
        if self.recorder is not None:
            if self.link is not None:
                with contextlib.suppress(ValueError):
                    self.link.listeners.remove(self.recorder.sample)
            self.recorder.close()
            self.recorder = None
        if self.record_dir is None:
            return
        from server.recording.store import Recorder

        info = self.twin.info
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        path = self.record_dir / f"{info.name}-{stamp}-run{self.run_id}.sqlite"
        self.recorder = Recorder(path, {"run_id": self.run_id, "source": info.source}, info=info)
        if self.link is not None:  # from the first sample this run heard on
            backlog = getattr(self.twin.source, "backlog", None)
            self.link.add_listener(self.recorder.sample, first=backlog)

    def attach_scene(self, scene) -> None:
        """A 3-D scene with `new_run(info)`, `update(frames, record, status)` and
        `new_bent_angle(alpha_rad)`; called from the session thread only."""
        self.scene = scene
        self._scene_call("new_run", self.twin.info)

    # ------------------------------------------------------------------ thread lifecycle
    def start(self) -> None:
        if self._thread is not None and self._thread.is_alive():
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._main, name="drilltwin-session", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> bool:
        """Stop the thread; True when it ended within `timeout`. Pending actions get 503."""
        self._stop.set()
        self._wake.set()
        self._builds.close(timeout)
        if self._thread is not None:
            self._thread.join(timeout)
        alive = self._thread is not None and self._thread.is_alive()
        self._fail_pending()
        if not alive and self.recorder is not None:
            self.recorder.close()
        return not alive

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _fail_pending(self) -> None:
        while True:
            try:
                _, _, fut = self._actions.get_nowait()
            except queue.Empty:
                return
            if not fut.done():
                fut.set_result(ActionResult(False, 503, "the session is shutting down"))

    # ------------------------------------------------------------------ actions (any thread)
    def submit(self, kind: str, **kw: Any) -> concurrent.futures.Future:
        """Queue an action for the session thread; the Future resolves to an ActionResult."""
        fut: concurrent.futures.Future = concurrent.futures.Future()
        if self._stop.is_set() or not self.alive:
            fut.set_result(ActionResult(False, 503, "the session is not running"))
            return fut
        self._actions.put((kind, kw, fut))
        self._wake.set()
        return fut

    def call(self, kind: str, timeout: float = 10.0, **kw: Any) -> ActionResult:
        """Blocking submit (for GUI callbacks on worker threads)."""
        try:
            return self.submit(kind, **kw).result(timeout)
        except concurrent.futures.TimeoutError:
            return ActionResult(False, 503, f"{kind}: the session did not answer in {timeout} s")

    async def acall(self, kind: str, timeout: float = 10.0, **kw: Any) -> ActionResult:
        fut = asyncio.wrap_future(self.submit(kind, **kw))
        try:
            return await asyncio.wait_for(fut, timeout)
        except TimeoutError:
            return ActionResult(False, 503, f"{kind}: the session did not answer in {timeout} s")

    def rebuild(
        self,
        update: dict | None = None,
        *,
        scenario: Scenario | None = None,
        what: str,
        start: bool | None = None,
        seed: int | None = None,
    ) -> concurrent.futures.Future:
        """A new run of `scenario` (or of the current one with `update` merged in), built off the
        session thread and then swapped in; it supersedes any build still under way. `start`:
        run it at once (None: if the current run is not idle); `seed`: the scenario's if None.
        Returns a Future of the ActionResult (any thread; never waits for the build)."""
        base = self.sc

        def make(cancelled: Callable[[], bool]):
            sc = scenario
            if sc is None:
                sc = updated_scenario(base, update or {})
            return sc, self._builder(sc, seed, cancelled), start

        return self._builds.request(what, make)

    @property
    def building(self) -> str | None:
        """What a new run is being built for, or None."""
        return self._builds.building

    def _build_changed(self) -> None:
        self._build_dirty = True
        self._wake.set()

    def _deliver_build(self, req: BuildRequest, built) -> None:
        """A build finished (worker thread): the session thread swaps it in, if still current."""
        sc, twin, start = built
        fut = self.submit("swap", scenario=sc, twin=twin, what=req.what, start=start, request=req)
        fut.add_done_callback(lambda f: _resolve(req.future, f.result()))
        if fut.done() and not fut.result().ok:
            self._discard(twin)

    def _discard(self, twin) -> None:
        """Drop a built run that will never run (superseded): its rig link source stops."""
        source = getattr(twin, "source", None)
        if source is not None and source is not getattr(self.twin, "source", None):
            with contextlib.suppress(Exception):
                if hasattr(source, "close"):
                    source.close()

    # ------------------------------------------------------------------ the thread
    def _main(self) -> None:
        period = 1.0 / self.feed_hz
        last = time.perf_counter()
        while not self._stop.is_set():
            now = time.perf_counter()
            try:
                self._iterate(now, last, period)
            except Exception as exc:  # whatever a run raises ends that run, not the service
                self._end_run_on_error(exc)
            last = now
            wait = period - (time.perf_counter() - now)
            if wait > 0:
                self._wake.wait(wait)
            self._wake.clear()

    def _iterate(self, now: float, last: float, period: float) -> None:
        """One loop iteration: actions, ticks, speed, looping, the feed and the scene."""
        dirty = self._drain()
        if self._build_dirty:
            self._build_dirty = False
            dirty = True
        frames: list[Frame] = []
        if self.state == "running" and self.link is not None:
            self._run_wall += now - last
            self._debt = self._mirror_debt()
            frames = self._advance(deadline=now + self.step_budget * period)
        elif self.state == "running":
            self._debt += (now - last) * self.speed
            self._run_wall += now - last
            frames = self._advance(deadline=now + self.step_budget * period)
        self._measure_speed(now)
        if self.state == "finished" and self.loop:
            dirty |= self._maybe_loop(now)
        if frames or dirty or self._link_changed() or time.time() - self._last_pub_wall > 1.0:
            self._publish()
        if frames or dirty:
            self._scene_call("update", frames, self.record, self.latest["status"])
        if now - self._last_scene_poll >= SCENE_POLL_S and hasattr(self.scene, "poll"):
            self._last_scene_poll = now
            self._scene_call("poll")

    def _link_changed(self) -> bool:
        """Mirror mode: the link connected, went stale or was lost since the state last
        published (the display shows a link's alarm at once, not at the next 1 s refresh)."""
        if self.link is None:
            return False
        st = self.link.status()
        shown = self._status.get("mirror") or {}
        now = (st.connected, st.stale, st.lost)
        return now != (shown.get("connected"), shown.get("stale"), shown.get("lost"))

    def _end_run_on_error(self, exc: BaseException) -> None:
        """A run raised (stepping, recording, publishing, looping): that run ends in the
        'error' state with the reason shown (status.error, an alarm); the thread goes on
        serving actions, so a reset, a start or another scenario starts a new run."""
        log.error("the run failed:\n%s", traceback.format_exc())
        self.state = "error"
        self.error = f"{type(exc).__name__}: {exc}"[:500]
        self._debt = 0.0
        try:
            self._publish()
        except Exception:  # even the state cannot be shown: publish what surely can be
            log.error("publishing the failed run's state failed:\n%s", traceback.format_exc())
            self._publish_minimal()

    def _mirror_debt(self) -> float:
        """Mirror mode: the simulated time the rig's samples cover beyond the twin's ticks."""
        src = getattr(self.twin, "source", None)
        due = src.ticks_due() if hasattr(src, "ticks_due") else 0
        return due * self.twin.info.dt_s + 1e-9

    def _advance(self, deadline: float) -> list[Frame]:
        twin = self.twin
        dt = twin.info.dt_s
        out: list[Frame] = []
        recorder = self.recorder
        try:
            while self._debt >= dt and not twin.done:
                if out and time.perf_counter() > deadline:
                    break
                if recorder is not None and recorder.behind():
                    break  # the recording first: see the module docstring
                out.append(twin.step())
                self._debt -= dt
        except Exception as exc:  # a bug in the core must not take the service down
            log.error("twin step failed:\n%s", traceback.format_exc())
            self.state = "error"
            self.error = f"{type(exc).__name__}: {exc}"
        if self._debt > dt:  # the budget ran out: drop the backlog, report the achieved speed
            self._debt = 0.0
        if self.link is not None:
            self._debt = 0.0
        if out:
            self._record(out)
        done = bool(out) and (out[-1].terminated or out[-1].truncated)
        if done and self.state == "running":
            self.state = "finished"
            self._debt = 0.0
            self._finished_at = time.perf_counter()
        return out

    def _record(self, frames: list[Frame]) -> None:
        with self._hist_lock:
            for f in frames:
                self._frames.append(f)
                self._times.append(float(f.t_s))
            if len(self._frames) > HISTORY_CAP:
                del self._frames[: HISTORY_CAP // 2]
                del self._times[: HISTORY_CAP // 2]
        self._alpha_rad = frames[-1].bent_angle_rad
        for f in frames:
            self.record.add(f)
            if self.recorder is not None:
                self.recorder.frame(f)
            for tr in f.transitions:
                if tr.reason.startswith("safety:"):
                    self._safety_reason = tr.reason
                    self._jam_pending = False
                elif tr.to_mode in DRILLING_MODES:
                    self._safety_reason = None
        self._last_frame_wall = time.time()
        if self._jam_pending and frames[-1].mode not in DRILLING_MODES:
            self._jam_pending = False

    def _measure_speed(self, now: float) -> None:
        s = self._speed_samples
        if self.state != "running":
            s.clear()
            self.achieved_speed = 0.0
            self.behind = False
            return
        s.append((now, self.record.t_end_s))
        while len(s) > 2 and now - s[0][0] > 2.0:
            s.popleft()
        if len(s) >= 2 and s[-1][0] - s[0][0] > 0.5:
            self.achieved_speed = (s[-1][1] - s[0][1]) / (s[-1][0] - s[0][0])
            self.behind = self.achieved_speed < 0.9 * self.speed
        else:
            self.achieved_speed = self.speed
            self.behind = False

    def _maybe_loop(self, now: float) -> bool:
        if self._finished_at is None or now - self._finished_at < self.loop_hold_s:
            return False
        if self._next_run_asked:
            return False
        self._next_run_asked = True
        seed = self.record.info.seed + 1
        self._next_run(seed, what=f"loop: next run (seed {seed})")
        return True

    def _next_run(self, seed: int, what: str) -> concurrent.futures.Future | ActionResult:
        """A fresh run with `seed`: a recording restarts from its start here (nothing to
        build); a Twin is built off the session thread and swapped in when ready."""
        if isinstance(self.twin, FramePlayer):
            self.twin.reset()
            self._do_new_twin(self.sc, self.twin, start=True)
            return ok("started a new run")
        return self.rebuild(scenario=self.sc, seed=seed, what=what, start=True)

    def _scene_call(self, name: str, *args) -> None:
        if self.scene is None:
            return
        try:
            getattr(self.scene, name)(*args)
        except Exception:  # the 3-D view must never stop the twin
            self.scene_errors += 1
            if self.scene_errors <= 5:
                log.warning("scene %s failed:\n%s", name, traceback.format_exc())

    # ------------------------------------------------------------------ action handlers
    def _drain(self) -> bool:
        dirty = False
        while True:
            try:
                kind, kw, fut = self._actions.get_nowait()
            except queue.Empty:
                return dirty
            handler: Callable[..., ActionResult] | None = getattr(self, f"_do_{kind}", None)
            try:
                if handler is None:
                    res = ActionResult(False, 404, f"unknown action '{kind}'")
                else:
                    res = handler(**kw)
            except Exception as exc:  # never let an action kill the thread
                log.error("action %s failed:\n%s", kind, traceback.format_exc())
                res = ActionResult(False, 500, f"{kind} failed: {type(exc).__name__}: {exc}")
            if isinstance(res, concurrent.futures.Future):  # a build: answered when it ends
                res.add_done_callback(lambda f, fut=fut: _resolve(fut, f.result()))
                dirty = True
                continue
            if res.ok:
                dirty = True
            self._status = self._status_now()  # the reply's status shows the action's effect
            _resolve(fut, res)

    def _do_start(self) -> ActionResult | concurrent.futures.Future:
        if self.state in ("running", "paused"):
            return conflict(f"start: the run is already {self.state} (use pause, resume or reset)")
        if self.state in ("finished", "error"):
            return self._next_run(self.record.info.seed, what="start: new run")
        self.state = "running"
        return ok("started")

    def _do_pause(self) -> ActionResult:
        if self.state != "running":
            return conflict(f"pause: the run is {self.state}, not running")
        self.state = "paused"
        return ok("paused")

    def _do_resume(self) -> ActionResult:
        if self.state != "paused":
            return conflict(f"resume: the run is {self.state}, not paused")
        self.state = "running"
        return ok("resumed")

    def _do_speed(self, speed: float) -> ActionResult:
        if self.link is not None:
            return conflict("speed: the twin mirrors a connected rig and runs on the rig's clock")
        if not (isinstance(speed, (int, float)) and math.isfinite(speed)):
            return invalid("speed: must be a number")
        if not SPEED_MIN <= speed <= SPEED_MAX:
            return invalid(f"speed: {speed:g} is outside {SPEED_MIN:.0f} to {SPEED_MAX:.0f}")
        self.speed = float(speed)
        self._speed_samples.clear()
        return ok(f"speed ×{speed:g}")

    def _do_jam(self) -> ActionResult:
        f = self.record.last
        if self.state != "running" or f is None or f.mode not in DRILLING_MODES or not f.on_bottom:
            mode = "not started" if f is None else f.mode
            return conflict(
                f"jam drilling: the bit is not drilling on bottom (mode {mode}, run {self.state})"
            )
        try:
            self.twin.jam()
        except ActionRefused as exc:
            return conflict(str(exc))
        self._jam_pending = True
        return ok("jam drilling: downhole motor stalled")

    def bent_angle_allowed(self) -> tuple[bool, str]:
        """Whether a bent-angle change is allowed now, and why (session thread's view)."""
        if self.demo:
            return True, "demo switch: the bent angle may change at any time"
        last = self.record.last
        if self.state in ("idle", "finished", "error") or last is None:
            return True, "the BHA is out of the hole"
        kicked_off = any(tr.to_mode == Mode.DIRECTIONAL_DRILLING for tr in self.record.transitions)
        if not kicked_off:
            return True, "before kick-off"
        mode = last.mode
        return False, (
            f"the BHA is in the hole after kick-off (mode {mode}); a bent sub can only be "
            "changed out of the hole or before kick-off (reset the run, or use the demo switch)"
        )

    def _do_bent_angle(self, bent_angle_deg: float) -> ActionResult:
        if self.link is not None:
            return conflict(
                "bent angle: the twin mirrors a connected rig; the rig's bent sub is what it is "
                "(load a scenario with that BHA)"
            )
        avail = self.sc.bha.bent_angles_available_deg
        match = next((a for a in avail if abs(a - bent_angle_deg) < 1e-6), None)
        if match is None:
            have = ", ".join(f"{a:g}" for a in avail)
            return invalid(
                f"bent_angle_deg: {bent_angle_deg:g}° is not in this scenario's BHA set ({have})"
            )
        allowed, why = self.bent_angle_allowed()
        if not allowed:
            return conflict(f"bent angle: {why}")
        try:
            self.twin.set_bent_angle(match)
        except ActionRefused as exc:
            return conflict(str(exc))
        self._alpha_rad = math.radians(match)
        self.sc = self.sc.model_copy(
            update={"bha": self.sc.bha.model_copy(update={"bent_angle_deg": match})}
        )
        self._scene_call("new_bent_angle", math.radians(match))
        return ok(f"bent angle {match:g}° ({why})")

    def _do_swap(
        self,
        scenario: Scenario,
        twin: Twin,
        what: str,
        start: bool | None = None,
        request: BuildRequest | None = None,
    ) -> ActionResult:
        if request is not None and not self._builds.is_current(request):
            self._discard(twin)
            return conflict(f"{what}: superseded by a newer request")
        if start is None:
            start = self.state != "idle"
        self._do_new_twin(scenario, twin, start=start)
        return ok(f"{what}: new run {self.run_id}" + ("" if start else " (idle: press start)"))

    def _do_new_twin(self, scenario: Scenario, twin: Twin, start: bool) -> None:
        old_source = getattr(self.twin, "source", None)
        if old_source is not None and old_source is not getattr(twin, "source", None):
            with contextlib.suppress(Exception):
                old_source.close()  # a mirror source stops hearing the rig
        self.sc = scenario
        self.twin = twin
        self.run_id += 1
        self.error = None
        self.state = "running" if start else "idle"
        self._new_run_state()
        self._scene_call("new_run", twin.info)

    def _do_seek(self, t_s: float) -> ActionResult:
        """Replay only: play on from recording time `t_s`. The display's run starts over
        (run_id + 1) with the Frames before t_s already played; paused stays paused."""
        player = self.twin
        if not isinstance(player, FramePlayer):
            what = "mirrors a connected rig" if self.link is not None else "is a simulation"
            return conflict(f"seek: only a replayed recording can seek; this run {what}")
        if not (isinstance(t_s, (int, float)) and math.isfinite(t_s)):
            return invalid("t_s: must be a number")
        lo, hi = player.start_s, player.end_s
        if not lo <= t_s <= hi:
            return invalid(f"t_s: {t_s:g} s is outside the recording ({lo:g} to {hi:g} s)")
        before = player.seek(float(t_s))
        self.run_id += 1
        self.error = None
        if self.state in ("finished", "error", "idle"):
            self.state = "running"
        self._new_run_state()
        self._scene_call("new_run", player.info)
        if before:
            self._record(before)
            self._scene_call("update", before, self.record, self._status_now())
        return ok(f"seek: t = {t_s:g} s (run {self.run_id})")

    def _do_summary(self) -> ActionResult:
        summary = self.record.summary(self._run_wall) if self.record.frames else None
        data = {"run_id": self.run_id, "state": self.state, "summary": jsonable(summary)}
        return ActionResult(True, 200, "summary", data)

    def _do_result(self) -> ActionResult:
        """The run so far as a RunResult whose record no later tick changes (for downloads),
        with its run id: `data` is (run_id, RunResult). 409 while the run has no frames — told
        here, on the session thread, so a new run swapped in just before is seen as such."""
        if not self.record.frames:
            return conflict("deliverables: the run has no frames yet (start it first)")
        rec = RunRecorder(self.record.info).extend(list(self.record.frames))
        result = RunResult(rec.summary(self._run_wall), rec.info, rec)
        return ActionResult(True, 200, "result", (self.run_id, result))

    @property
    def run_wall_s(self) -> float:
        """Wall time this run has spent running, s."""
        return self._run_wall

    # ------------------------------------------------------------------ read-outs (any thread)
    def status(self) -> dict:
        """The run status the session thread last published (safe from any thread)."""
        return dict(self._status)

    def _status_now(self) -> dict:
        info, bha = self.record.info, self.sc.bha
        allowed, why = self.bent_angle_allowed()
        return {
            "state": self.state,
            "run_id": self.run_id,
            "speed": self.speed,
            "achieved_speed": round(float(self.achieved_speed), 2),
            "behind": bool(self.behind),
            "tick": len(self.record.frames),
            "scenario": self.sc.name,
            "seed": int(info.seed),
            "controller": self.sc.controller.kind,
            "path_method": self.sc.path.method,
            "bent_angle_deg": round(math.degrees(self._alpha_rad), 6),
            "bha_dls_deg_m": math.degrees(dls_for_bent_angle(self._alpha_rad, bha.l1_m, bha.l2_m)),
            "bent_angles_available_deg": list(self.sc.bha.bent_angles_available_deg),
            "bent_angle_change_allowed": allowed,
            "bent_angle_reason": why,
            "demo": self.demo,
            "loop": self.loop,
            "error": self.error,
            "building": self._builds.building,
            "build_error": None if self._builds.failure is None else self._builds.failure.message,
            "source": info.source,
            "mirror": None if self.link is None else self.link.status().as_dict(),
            "recording": None if self.recorder is None else str(self.recorder.path),
            "shadow": alarm_rules.shadow_thresholds(self.sc) if self.sc.shadow.enabled else None,
            "recorder": None if self.recorder is None else self.recorder.status().as_dict(),
            "replay": self._replay_span(),
        }

    def _replay_span(self) -> dict | None:
        """A replay's span on the recording's clock (the seek control's range), else None."""
        if not isinstance(self.twin, FramePlayer):
            return None
        return {"start_s": self.twin.start_s, "end_s": self.twin.end_s}

    def _publish(self) -> None:
        rec = self.record
        f = rec.last
        self._status = status = self._status_now()
        trans = rec.transitions[-RECENT_TRANSITIONS:]
        alarm_list = alarm_rules.alarms(
            f,
            self.sc,
            run_state=self.state,
            safety_reason=self._safety_reason,
            jam_pending=self._jam_pending,
            behind=self.behind and self.link is None,
            speed=self.speed,
            achieved_speed=self.achieved_speed,
            error=self.error,
            building=status["building"],
            build_error=status["build_error"],
        )
        if self.link is not None:
            from server.riglink.mirror import mirror_alarms
            from server.riglink.status import LinkStatus

            alarm_list = mirror_alarms(LinkStatus(**status["mirror"])) + alarm_list
        if self.recorder is not None:
            from server.recording.store import RecorderStatus, recording_alarms

            alarm_list = recording_alarms(RecorderStatus(**status["recorder"])) + alarm_list
        state = {
            "schema_version": SCHEMA_VERSION,
            "seq": self.seq + 1,
            "wall_time_s": self._last_frame_wall,
            "t_s": float(rec.t_end_s),
            "mode": Mode.TAG_ROCK.value if f is None else f.mode,
            "phase": "vertical" if f is None else f.phase,
            "reason": "the run has not started" if f is None else f.reason,
            "status": status,
            "alarms": alarm_list,
            "tool_face": None if f is None else alarm_rules.tool_face(f),
            "guidance": [] if f is None else [guidance_to_wire(g) for g in f.guidance],
            "recent_transitions": [
                {
                    "t_s": tr.t_s,
                    "from_mode": tr.from_mode,
                    "to_mode": tr.to_mode,
                    "reason": tr.reason,
                }
                for tr in reversed(trans)
            ],
            "frame": None if f is None else frame_to_wire(f),
        }
        try:
            payload = json.dumps(state, separators=(",", ":"), allow_nan=False)
        except (TypeError, ValueError):  # a non-finite or non-JSON value slipped through
            state = jsonable(state)
            payload = json.dumps(state, separators=(",", ":"), allow_nan=False, default=str)
        self._emit(state, payload)

    def _emit(self, state: dict, payload: str) -> None:
        self.seq += 1
        self.latest = state
        self.latest_pair = (self.seq, payload)  # one assignment: readers never see a mix
        self._last_pub_wall = time.time()
        self.hub.publish(self.seq, payload)

    def _publish_minimal(self) -> None:
        """A LiveState without the run's Frame: the status and the error, nothing computed."""
        status = {**self._status, "state": self.state, "error": self.error}
        self._status = status
        state = {
            "schema_version": SCHEMA_VERSION,
            "seq": self.seq + 1,
            "wall_time_s": time.time(),
            "t_s": float(self.latest.get("t_s", 0.0)),
            "mode": str(self.latest.get("mode", Mode.TAG_ROCK.value)),
            "phase": str(self.latest.get("phase", "vertical")),
            "reason": f"the run failed: {self.error}",
            "status": status,
            "alarms": [alarm_rules.alarm("alarm", "error", str(self.error))],
            "tool_face": None,
            "guidance": [],
            "recent_transitions": [],
            "frame": None,
        }
        self._emit(state, json.dumps(jsonable(state), separators=(",", ":"), default=str))

    _last_pub_wall = 0.0

    def frames_since(
        self, since: float, limit: int, every: int = 1
    ) -> tuple[int, list[Frame], float | None]:
        """Frames with t_s > since (every `every`-th), at most `limit`; and the next `since`."""
        with self._hist_lock:
            frames, times, run_id = self._frames, self._times, self.run_id
            i = bisect.bisect_right(times, since)
            chunk = frames[i : i + limit * every : every]
            more = i + limit * every < len(frames)
        next_since = float(chunk[-1].t_s) if chunk and more else None
        return run_id, chunk, next_since

    def health(self) -> dict:
        return {
            # the service: a run that failed is shown by `state` and the status's error
            "status": "ok" if self.alive else "degraded",
            "stepping": self.alive and self.state == "running",
            "thread_alive": self.alive,
            "state": self.state,
            "t_s": float(self.latest.get("t_s", 0.0)),
            "tick": int(self._status.get("tick", 0)),
            "seq": self.seq,
            "subscribers": len(self.hub.subscribers),
            "building": self._builds.building,
            "scene_errors": self.scene_errors,
            "dropped": self.hub.dropped_total + sum(s.dropped for s in self.hub.subscribers),
            "uptime_s": time.time() - self.started_wall,
        }
