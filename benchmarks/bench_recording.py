"""Recording throughput and size: Frames per second the SQLite recorder writes, bytes per hour.

    python benchmarks/bench_recording.py [--frames 3000] [--scenario scenarios/s3-competition-surveys.yaml]

The Frames come from a real run (made first, not timed). Throughput = Frames / (wall time from
the first `frame()` call to `close()` returning), i.e. encoding (exact JSON) and the SQLite
writes on the recorder's thread. Size per hour = file size per Frame × 36 000 (10 Frames/s).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from server.recording.store import Recorder  # noqa: E402
from sim_core.config import load_scenario  # noqa: E402
from sim_core.twin import Twin  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=3000)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "s3-competition-surveys.yaml"))
    args = ap.parse_args()
    twin = Twin(load_scenario(args.scenario), seed=1)
    frames = [twin.step() for _ in range(args.frames)]
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "bench.sqlite"
        t0 = time.perf_counter()
        rec = Recorder(path, info=twin.info)
        for f in frames:
            rec.frame(f)
        rec.close(timeout=None)
        wall = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in Path(d).iterdir())
    per_frame = size / len(frames)
    print(f"recorded {len(frames)} Frames in {wall:.2f} s: {len(frames) / wall:,.0f} Frames/s")
    print(
        f"file {size / 1e6:.1f} MB: {per_frame / 1e3:.2f} kB a Frame, "
        f"{per_frame * 36000 / 1e6:.0f} MB an hour at 10 Frames/s"
    )


if __name__ == "__main__":
    main()
