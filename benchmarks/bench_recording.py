"""Recording throughput and size: Frames per second the SQLite recorder writes, bytes per hour.

    python benchmarks/bench_recording.py [--frames 3000] [--scenario scenarios/s3-competition-surveys.yaml]

The Frames come from a real run (made first, not timed), with one Measurement sample per Frame
(as a mirrored run records them). Printed:

- the row encodings compared: µs to encode one Frame and bytes a Frame, for the JSON rows of
  schema version 1 (`codec.dumps`), pickle (for scale only: it cannot be read safely), and the
  MessagePack rows the recorder writes (`rows.RowEncoder`), with and without zlib;
- the recorder end to end, Frames alone (a simulated run) and with a sample each (a mirrored
  run): Frames / wall time from the first `frame()` call to `close()` returning, and the
  writer thread's CPU time per Frame (encoding and the SQLite writes; the figure a loaded
  machine changes least), against the Frames/s a ×200 run asks for (2,000 at dt = 0.1 s);
- file size per hour of run (10 Frames/s at dt = 0.1 s, whatever the speed).
"""

from __future__ import annotations

import argparse
import os
import pickle
import sys
import tempfile
import time
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from server.recording.codec import dumps  # noqa: E402
from server.recording.rows import RowEncoder  # noqa: E402
from server.recording.store import Recorder  # noqa: E402
from sim_core.config import load_scenario  # noqa: E402
from sim_core.twin import Twin  # noqa: E402


def _encodings(frames: list) -> None:
    enc = RowEncoder()
    options = {
        "JSON rows (schema 1)": dumps,
        "pickle (unsafe to read)": lambda f: pickle.dumps(f, 5),
        "MessagePack rows (schema 2)": enc.encode,
        "MessagePack rows + zlib 1": lambda f: zlib.compress(enc.encode(f), 1),
    }
    print(f"{'encoding':30s} {'CPU µs/Frame':>12s} {'B/Frame':>8s}")
    for name, fn in options.items():
        t0 = time.process_time()
        out = [fn(f) for f in frames]
        us = (time.process_time() - t0) / len(frames) * 1e6
        print(f"{name:30s} {us:12.0f} {sum(map(len, out)) / len(out):8.0f}")


def _recorder(frames: list, samples: list | None, dt_s: float, info) -> int:
    """Record; print Frames/s (wall) and the writer's CPU per Frame; the file's bytes."""
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "bench.sqlite"
        rec = Recorder(path, info=info)
        t0 = time.perf_counter()
        for k, f in enumerate(frames):
            rec.frame(f)
            if samples is not None:
                rec.sample(samples[k])
        rec.close(timeout=None)
        wall = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in Path(d).iterdir())
    n = len(frames)
    need = 200 / dt_s
    cpu_us = rec.cpu_s / n * 1e6
    what = f"{n} Frames" + ("" if samples is None else f" + {n} samples")
    print(
        f"recorder, {what}: {wall:.2f} s, {n / wall:,.0f} Frames/s wall; writer CPU "
        f"{cpu_us:.0f} µs a Frame = {1e6 / cpu_us:,.0f} Frames/s a core "
        f"(a ×200 run asks {need:,.0f}: ×{n / wall / need:.1f} margin on this machine now, "
        f"×{1e6 / cpu_us / need:.1f} a core)"
    )
    return size


def _sizes(what: str, size: int, n: int, dt_s: float) -> None:
    per_frame = size / n
    print(
        f"  file ({what}): {size / 1e6:.1f} MB, {per_frame / 1e3:.2f} kB a Frame, "
        f"{per_frame * 3600 / dt_s / 1e6:.0f} MB an hour of run ({1 / dt_s:.0f} Frames/s)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=3000)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "s3-competition-surveys.yaml"))
    args = ap.parse_args()
    twin = Twin(load_scenario(args.scenario), seed=1)
    frames, samples = [], []
    for _ in range(args.frames):
        frames.append(twin.step())
        samples.append(twin.meas)
    _encodings(frames)
    dt = twin.info.dt_s
    _sizes("Frames only", _recorder(frames, None, dt, twin.info), len(frames), dt)
    _sizes("Frames + samples", _recorder(frames, samples, dt, twin.info), len(frames), dt)
    print(f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
