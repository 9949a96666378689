"""A run's files written one after the other against the time series forked off meanwhile.

    python benchmarks/bench_write_outputs.py [--repeat 3] [--scenario scenarios/s3-competition-noisy.yaml]

One run is made first (not timed); then `server.outputs.run_files.write_outputs` writes its
files (summary, time series, scenario, plots, survey, report) into fresh directories, in turn
with `concurrent=False` and `concurrent=True`. Printed for each: wall time and CPU time (this
process's and the forked child's), s. The fork is taken only with a second CPU, off macOS and
with no other thread running (`run_files._forking`); the line says whether it was.
"""

from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from server.outputs import run_files  # noqa: E402
from sim_core.config import load_scenario  # noqa: E402
from sim_core.twin import Twin  # noqa: E402


def _children_cpu_s() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios/s3-competition-noisy.yaml"))
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    result = Twin(sc, seed=args.seed).run()
    import server.outputs.plots  # noqa: F401  (matplotlib's import is not the writing's)

    print(
        f"{sc.name}, seed {args.seed}: {len(result.rows)} rows; fork here: {run_files._forking()}"
    )
    for _ in range(args.repeat):
        for concurrent in (False, True):
            with tempfile.TemporaryDirectory() as d:
                t0, c0, k0 = time.perf_counter(), time.process_time(), _children_cpu_s()
                run_files.write_outputs(
                    result, Path(d), plots=True, scenario=sc, concurrent=concurrent
                )
                wall = time.perf_counter() - t0
                cpu = time.process_time() - c0 + _children_cpu_s() - k0
            how = "concurrent" if concurrent else "one after the other"
            print(f"  {how:20s} wall {wall:5.2f} s   CPU {cpu:5.2f} s (child's included)")


if __name__ == "__main__":
    main()
