"""One SQLite file per run: every Frame and every received sample, written as they arrive.

Schema (version `SCHEMA_VERSION`, in `meta`):

    meta(key TEXT PRIMARY KEY, value TEXT)  -- schema_version, created_utc_s, run (JSON), info
    frames(seq INTEGER PRIMARY KEY, t_s REAL, utc_s REAL, wall_utc_s REAL, data TEXT)
    samples(seq INTEGER PRIMARY KEY, source TEXT, t_s REAL, utc_s REAL, wall_utc_s REAL, data TEXT)

`info` is the run's RunInfo (scenario, seed, targets, reference path, BHA, source) and `data`
each record, both as exact JSON (`codec.dumps`); `t_s` the twin's time, `utc_s` the run's clock
(the rig's for a connected rig, the start of the run plus t_s in simulation), `wall_utc_s` when
it was written. The file is in WAL mode; the `Recorder` writes on its own thread and commits at
least every `commit_every_s` (0.25 s), so a process killed with SIGKILL loses at most that much
(a committed WAL transaction is in the OS's hands the moment it commits). The caller's
`frame()`/`sample()` only put the record on a queue: recording never holds up the loop.
"""

from __future__ import annotations

import json
import queue
import sqlite3
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from server.recording.codec import dumps, loads

SCHEMA_VERSION = 1
_DDL = (
    "CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL)",
    "CREATE TABLE IF NOT EXISTS frames(seq INTEGER PRIMARY KEY, t_s REAL NOT NULL, "
    "utc_s REAL, wall_utc_s REAL NOT NULL, data TEXT NOT NULL)",
    "CREATE TABLE IF NOT EXISTS samples(seq INTEGER PRIMARY KEY, source TEXT NOT NULL, "
    "t_s REAL NOT NULL, utc_s REAL, wall_utc_s REAL NOT NULL, data TEXT NOT NULL)",
    "CREATE INDEX IF NOT EXISTS frames_t ON frames(t_s)",
)


class RecordingError(RuntimeError):
    """Not a recording, a newer schema, or a file that cannot be opened."""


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
    ):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.start_utc_s = time.time() if start_utc_s is None else start_utc_s
        self.commit_every_s = commit_every_s
        self.q: queue.SimpleQueue = queue.SimpleQueue()
        self.written = {"frames": 0, "samples": 0}
        self.error: str | None = None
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
        self._thread = threading.Thread(target=self._main, name="recorder", daemon=True)
        self._thread.start()

    def _connect(self) -> sqlite3.Connection:
        con = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=NORMAL")
        return con

    # ------------------------------------------------------------------ the caller's side
    def frame(self, frame: Any, utc_s: float | None = None) -> None:
        """Queue a Frame (never blocks)."""
        t = float(frame.t_s)
        self.q.put(("frames", None, t, self.start_utc_s + t if utc_s is None else utc_s, frame))

    def sample(self, m: Any, source: str = "rig") -> None:
        """Queue a received sample (a Measurement; a rig's carries `utc_s`)."""
        utc = getattr(m, "utc_s", None)
        self.q.put(("samples", source, float(m.t_s), utc, m))

    def set_meta(self, key: str, value: Any) -> None:
        """Queue a run-information entry (JSON), e.g. the summary at the end."""
        self.q.put(("meta", key, 0.0, None, value))

    def close(self, timeout: float | None = 10.0) -> None:
        """Write what is queued, commit and close."""
        if not self._closed.is_set():
            self.q.put(None)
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
                batch, done = self._gather()
                if batch:
                    self._write(con, batch)
        except Exception as exc:  # a full disk must not take the loop down: say so
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            con.close()

    def _gather(self) -> tuple[list, bool]:
        batch = []
        end = time.monotonic() + self.commit_every_s
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return batch, False
            try:
                item = self.q.get(timeout=left)
            except queue.Empty:
                return batch, False
            if item is None:
                while True:  # whatever was queued before the close
                    try:
                        rest = self.q.get_nowait()
                    except queue.Empty:
                        return batch, True
                    if rest is not None:
                        batch.append(rest)
            batch.append(item)

    def _write(self, con: sqlite3.Connection, batch: list) -> None:
        wall = time.time()
        frames, samples, meta = [], [], []
        for table, source, t, utc, obj in batch:
            if table == "frames":
                frames.append((t, utc, wall, dumps(obj)))
            elif table == "samples":
                samples.append((source, t, utc, wall, dumps(obj)))
            else:
                meta.append((source, json.dumps(obj, default=str)))
        con.execute("BEGIN")
        con.executemany("INSERT INTO frames(t_s, utc_s, wall_utc_s, data) VALUES (?,?,?,?)", frames)
        con.executemany(
            "INSERT INTO samples(source, t_s, utc_s, wall_utc_s, data) VALUES (?,?,?,?,?)", samples
        )
        con.executemany("INSERT OR REPLACE INTO meta VALUES (?, ?)", meta)
        con.execute("COMMIT")
        self.written["frames"] += len(frames)
        self.written["samples"] += len(samples)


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
        for (data,) in self._rows("frames", since_t_s):
            yield loads(data)

    def frame_rows(self) -> Iterator[tuple[float, float, Any]]:
        """(t_s, utc_s, Frame) in order."""
        q = "SELECT t_s, utc_s, data FROM frames ORDER BY seq"
        for t, utc, data in self.con.execute(q):
            yield t, utc, loads(data)

    def samples(self) -> Iterator[tuple[str, Any]]:
        """(source, sample) in the order received."""
        for source, data in self.con.execute("SELECT source, data FROM samples ORDER BY seq"):
            yield source, loads(data)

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
