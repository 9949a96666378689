"""One SQLite file per run: every Frame and every received sample, written as they arrive.

Schema (version `SCHEMA_VERSION`, in `meta`):

    meta(key TEXT PRIMARY KEY, value TEXT)  -- schema_version, created_utc_s, run (JSON), info
    classes(id INTEGER PRIMARY KEY, ref TEXT, fields TEXT)  -- the rows' class table (v2)
    frames(seq INTEGER PRIMARY KEY, t_s REAL, utc_s REAL, wall_utc_s REAL, data BLOB)
    samples(seq INTEGER PRIMARY KEY, source TEXT, t_s REAL, utc_s REAL, wall_utc_s REAL, data BLOB)

`info` is the run's RunInfo (scenario, seed, targets, reference path, BHA, source) as exact JSON
(`codec.dumps`); `data` each record as a compact MessagePack row (`rows`; version 1 files hold
`codec` JSON there and still open); `t_s` the twin's time, `utc_s` the run's clock (the rig's
for a connected rig, the start of the run plus t_s in simulation), `wall_utc_s` when it was
written.

Writing: the caller's `frame()`/`sample()` only put the record on a bounded queue and never
block. The `Recorder`'s own thread takes what is queued, encodes it and inserts it in one
transaction (executemany) at least every `commit_every_s` (0.25 s) of wall time; the file is in
WAL mode, and a committed WAL transaction is in the OS's hands the moment it commits, so a
process killed with SIGKILL loses what was queued in the last ~0.3 s. `status()` says how far
behind the writer is (`lag_s`: the age of the oldest record not yet committed); a session
stops stepping ahead of a writer more than `BEHIND_S` behind (the run goes slower and says so),
and a record that finds the queue full is counted in `dropped` and raised as an alarm
(`alarms`), never lost silently.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from server.alarms import alarm
from server.recording.codec import dumps, loads
from server.recording.rows import RowDecoder, RowEncoder

SCHEMA_VERSION = 2
BEHIND_S = 0.6  # a writer this far behind holds the session back (see the module docstring)
MAX_QUEUED = 20_000  # records queued at most (~10 s of a ×200 run)
PAGE_SIZE = 16_384  # B: ~5 rows of ~2.7 kB a page (4 kB pages hold one and waste a third)
MAX_BATCH = 1_000  # records in one transaction at most (~0.2 s of encoding)
_DDL = (
    "CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL)",
    "CREATE TABLE IF NOT EXISTS classes(id INTEGER PRIMARY KEY, ref TEXT NOT NULL, fields TEXT)",
    "CREATE TABLE IF NOT EXISTS frames(seq INTEGER PRIMARY KEY, t_s REAL NOT NULL, "
    "utc_s REAL, wall_utc_s REAL NOT NULL, data BLOB NOT NULL)",
    "CREATE TABLE IF NOT EXISTS samples(seq INTEGER PRIMARY KEY, source TEXT NOT NULL, "
    "t_s REAL NOT NULL, utc_s REAL, wall_utc_s REAL NOT NULL, data BLOB NOT NULL)",
    "CREATE INDEX IF NOT EXISTS frames_t ON frames(t_s)",
)


class RecordingError(RuntimeError):
    """Not a recording, a newer schema, or a file that cannot be opened."""


@dataclass(frozen=True)
class RecorderStatus:
    """How the recording keeps up: counts written, the backlog and its age, losses, failure."""

    path: str
    frames: int  # Frames committed
    samples: int  # samples committed
    backlog: int  # records queued or being written, not yet committed
    lag_s: float  # age of the oldest record not yet committed, s (0 when none)
    dropped: int  # records not recorded: the queue was full
    error: str | None  # the writer stopped (a full disk, …)

    @property
    def behind(self) -> bool:
        return self.error is None and self.lag_s > BEHIND_S

    def as_dict(self) -> dict:
        return asdict(self)


class Recorder:
    """Writes a run's Frames and samples to `path` on a background thread."""

    def __init__(
        self,
        path: str | Path,
        run: dict[str, Any] | None = None,
        *,
        info: Any = None,
        start_utc_s: float | None = None,
        commit_every_s: float = 0.25,
        max_queued: int = MAX_QUEUED,
    ):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.start_utc_s = time.time() if start_utc_s is None else start_utc_s
        self.commit_every_s = commit_every_s
        self.max_queued = max_queued
        self.q: deque = deque()  # append and popleft are atomic: no lock per record
        self.written = {"frames": 0, "samples": 0}
        self.dropped = 0
        self._drop_lock = threading.Lock()
        self.cpu_s = 0.0  # the writer thread's CPU time encoding and writing, s
        self.error: str | None = None
        self._in_flight: tuple[int, float] | None = None  # (records, oldest queued at)
        self._encoder = RowEncoder()
        con = self._connect()
        with con:
            for ddl in _DDL:
                con.execute(ddl)
            meta = {
                "schema_version": str(SCHEMA_VERSION),
                "created_utc_s": repr(self.start_utc_s),
                "run": json.dumps(run or {}, default=str),
            }
            if info is not None:
                meta["info"] = dumps(info)
            con.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", meta.items())
        con.close()
        self._closed = threading.Event()
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._main, name="recorder", daemon=True)
        self._thread.start()

    def _connect(self) -> sqlite3.Connection:
        con = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        con.execute(f"PRAGMA page_size={PAGE_SIZE}")  # a new file only (before WAL)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=NORMAL")
        return con

    # ------------------------------------------------------------------ the caller's side
    def frame(self, frame: Any, utc_s: float | None = None) -> None:
        """Queue a Frame (never blocks)."""
        t = float(frame.t_s)
        self._put(("frames", None, t, self.start_utc_s + t if utc_s is None else utc_s, frame))

    def sample(self, m: Any, source: str = "rig") -> None:
        """Queue a received sample (a Measurement; a rig's carries `utc_s`)."""
        utc = getattr(m, "utc_s", None)
        self._put(("samples", source, float(m.t_s), utc, m))

    def set_meta(self, key: str, value: Any) -> None:
        """Queue a run-information entry (JSON), e.g. the summary at the end."""
        self._put(("meta", key, 0.0, None, value))

    def _put(self, item: tuple) -> None:
        # the writer stopped (alarmed) or the queue is full: counted, under a lock (the session
        # and the link's I/O thread both record)
        if self.error is not None or len(self.q) >= self.max_queued:
            with self._drop_lock:
                self.dropped += 1
            return
        self.q.append((*item, time.monotonic()))

    def lag_s(self) -> float:
        """Age of the oldest record not yet committed, s (0 when none; safe from any thread)."""
        flight = self._in_flight
        oldest = flight[1] if flight else None
        if oldest is None:
            try:
                oldest = self.q[0][-1]
            except IndexError:  # nothing queued (or taken meanwhile)
                return 0.0
        return max(0.0, time.monotonic() - oldest)

    def behind(self) -> bool:
        """More than BEHIND_S behind: whoever feeds it should wait (not once it has failed)."""
        return self.error is None and self.lag_s() > BEHIND_S

    def status(self) -> RecorderStatus:
        """How the writer keeps up (safe from any thread)."""
        flight = self._in_flight
        return RecorderStatus(
            path=str(self.path),
            frames=self.written["frames"],
            samples=self.written["samples"],
            backlog=len(self.q) + (flight[0] if flight else 0),
            lag_s=round(self.lag_s(), 3),
            dropped=self.dropped,
            error=self.error,
        )

    def close(self, timeout: float | None = 10.0) -> None:
        """Write what is queued, commit and close."""
        if not self._closed.is_set():
            self._closing.set()
            self._thread.join(timeout)
            self._closed.set()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ the writer thread
    def _main(self) -> None:
        con = self._connect()
        try:
            done = False
            while not done:
                done = self._closing.wait(self.commit_every_s)
                while self.q:  # all that is queued, MAX_BATCH at a time
                    self._in_flight = (min(len(self.q), MAX_BATCH), self.q[0][-1])
                    cpu = time.thread_time()
                    self._write(con, self._take())
                    self.cpu_s += time.thread_time() - cpu
                    self._in_flight = None
        except Exception as exc:  # a full disk must not take the loop down: say so
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            self._in_flight = None
            con.close()

    def _take(self) -> list:
        """Up to MAX_BATCH of the queued records, oldest first."""
        q, batch = self.q, []
        try:
            while len(batch) < MAX_BATCH:
                batch.append(q.popleft())
        except IndexError:  # the queue is empty
            pass
        return batch

    def _write(self, con: sqlite3.Connection, batch: list) -> None:
        wall = time.time()
        enc = self._encoder.encode
        frames, samples, meta = [], [], []
        for table, source, t, utc, obj, _ in batch:
            if table == "frames":
                frames.append((t, utc, wall, enc(obj)))
            elif table == "samples":
                samples.append((source, t, utc, wall, enc(obj)))
            else:
                meta.append((source, json.dumps(obj, default=str)))
        classes = [(i, ref, json.dumps(names)) for i, (ref, names) in self._encoder.new_classes()]
        con.execute("BEGIN")
        con.executemany("INSERT INTO classes(id, ref, fields) VALUES (?,?,?)", classes)
        con.executemany("INSERT INTO frames(t_s, utc_s, wall_utc_s, data) VALUES (?,?,?,?)", frames)
        con.executemany(
            "INSERT INTO samples(source, t_s, utc_s, wall_utc_s, data) VALUES (?,?,?,?,?)", samples
        )
        con.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", meta)
        con.execute("COMMIT")
        self.written["frames"] += len(frames)
        self.written["samples"] += len(samples)


def recording_alarms(status: RecorderStatus | None) -> list[dict]:
    """Rig-floor alarms from a recorder's status: failed, records dropped, falling behind."""
    if status is None:
        return []
    out = []
    if status.error:
        out.append(
            alarm("alarm", "recording_failed", f"recording stopped: {status.error} ({status.path})")
        )
    if status.dropped:
        out.append(
            alarm(
                "alarm",
                "recording_dropped",
                f"recording: {status.dropped} records not recorded (the writer could not keep up)",
            )
        )
    if status.behind:
        out.append(
            alarm(
                "warning",
                "recording_behind",
                f"recording {status.lag_s:.1f} s behind ({status.backlog} records "
                "queued); the run is held back until it catches up",
            )
        )
    return out


class Recording:
    """A recording opened read-only."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise RecordingError(f"{self.path}: no such file")
        try:
            self.con = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True)
            rows = dict(self.con.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.DatabaseError as exc:
            raise RecordingError(f"{self.path}: not a drilltwin recording ({exc})") from None
        version = int(rows.get("schema_version", "0"))
        if version < 1 or version > SCHEMA_VERSION:
            raise RecordingError(
                f"{self.path}: recording schema version {version}, this drilltwin reads "
                f"1 to {SCHEMA_VERSION}"
            )
        self.schema_version = version
        self.start_utc_s = float(rows.get("created_utc_s", "nan"))
        self.meta = {k: v for k, v in rows.items() if k not in ("schema_version", "created_utc_s")}
        self.run = json.loads(self.meta.get("run", "{}"))
        self._decode = loads if version == 1 else RowDecoder(self._class_table).decode

    def _class_table(self) -> dict[int, tuple[str, list[str] | None]]:
        rows = self.con.execute("SELECT id, ref, fields FROM classes").fetchall()
        return {i: (ref, json.loads(names)) for i, ref, names in rows}

    @property
    def info(self) -> Any:
        """The run's RunInfo, or None when the recording has none."""
        text = self.meta.get("info")
        return None if text is None else loads(text)

    def result(self):
        """The run rebuilt from its Frames (sim_core.record): summary, survey, paths."""
        from sim_core.record import RunRecorder

        info = self.info
        if info is None:
            raise RecordingError(f"{self.path}: the recording has no run information")
        return RunRecorder(info).extend(self.frames()).result()

    def count(self, table: str = "frames") -> int:
        return self.con.execute(f"SELECT count(*) FROM {_table(table)}").fetchone()[0]

    def frames(self, since_t_s: float | None = None) -> Iterator[Any]:
        """The recorded Frames in order (from `since_t_s` on)."""
        decode = self._decode
        for (data,) in self._rows("frames", since_t_s):
            yield decode(data)

    def frame_rows(self) -> Iterator[tuple[float, float, Any]]:
        """(t_s, utc_s, Frame) in order."""
        q = "SELECT t_s, utc_s, data FROM frames ORDER BY seq"
        for t, utc, data in self.con.execute(q):
            yield t, utc, self._decode(data)

    def samples(self) -> Iterator[tuple[str, Any]]:
        """(source, sample) in the order received."""
        for source, data in self.con.execute("SELECT source, data FROM samples ORDER BY seq"):
            yield source, self._decode(data)

    def _rows(self, table: str, since: float | None):
        if since is None:
            return self.con.execute(f"SELECT data FROM {_table(table)} ORDER BY seq")
        return self.con.execute(
            f"SELECT data FROM {_table(table)} WHERE t_s >= ? ORDER BY seq", (since,)
        )

    def integrity_ok(self) -> bool:
        return self.con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"

    def close(self) -> None:
        self.con.close()

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _table(name: str) -> str:
    if name not in ("frames", "samples"):
        raise ValueError(f"no table {name}")
    return name
