"""Start-up cost of the `drilltwin` command: `--help`, the imports of each subcommand, and the
overhead of `drilltwin run` besides the run itself.

    python benchmarks/bench_cli_startup.py [--repeat 5] [--scenario scenarios/s1-simple.yaml]

Every figure comes from a fresh interpreter (`sys.executable`), as a user's shell would start
one; the median of `--repeat` tries is printed. `drilltwin run` is split into its stages as
`server.cli.cmd_run` does them: imports, loading the scenario and building the twin, the run
(`Twin.run`), writing the files (with and without the plots), and the whole process.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: what each subcommand imports when it runs (see server/cli.py)
SUBCOMMAND_IMPORTS = {
    "run": "import server.outputs.console, server.outputs.run_files, sim_core.config, sim_core.twin",
    "serve": "import server.app",
}

_STAGES = """
import json, sys, time
time.perf_counter = time.process_time if sys.argv[4] == "cpu" else time.perf_counter
t0 = time.perf_counter()
from server.outputs.console import print_summary
from server.outputs.run_files import write_outputs
from sim_core.config import load_scenario
from sim_core.twin import Twin
t1 = time.perf_counter()
sc = load_scenario(sys.argv[1])
twin = Twin(sc)
t2 = time.perf_counter()
result = twin.run()
t3 = time.perf_counter()
write_outputs(result, __import__("pathlib").Path(sys.argv[2]), plots=sys.argv[3] == "1", scenario=sc)
t4 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "build": t2 - t1, "run": t3 - t2, "write": t4 - t3}))
"""


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _wall_cpu(cmd: list[str]) -> tuple[float, float]:
    c0, t0 = _children_cpu(), time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
    return time.perf_counter() - t0, _children_cpu() - c0


def median_wall(cmd: list[str], repeat: int) -> tuple[float, float]:
    """Median wall time and median CPU time (user + system) of `cmd`, s."""
    tries = [_wall_cpu(cmd) for _ in range(repeat)]
    return statistics.median(t[0] for t in tries), statistics.median(t[1] for t in tries)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "s1-simple.yaml"))
    a = ap.parse_args()
    py = sys.executable

    print("wall time (CPU time: user + system, less sensitive to a loaded machine)")
    bare, bare_cpu = median_wall([py, "-c", "pass"], a.repeat)
    helps, helps_cpu = median_wall([py, "-m", "server.cli", "--help"], a.repeat)
    print(f"python -c pass                 {bare:6.3f} s ({bare_cpu:.3f} s) the interpreter alone")
    print(f"drilltwin --help               {helps:6.3f} s ({helps_cpu:.3f} s) target ≤ 0.3 s")
    for name, stmt in SUBCOMMAND_IMPORTS.items():
        t, c = median_wall([py, "-c", stmt], a.repeat)
        print(
            f"imports of `drilltwin {name:<5}`   {t - bare:6.3f} s ({c - bare_cpu:.3f} s) "
            "over the bare interpreter"
        )

    with tempfile.TemporaryDirectory() as tmp:
        for plots, clock in ((True, "wall"), (True, "cpu"), (False, "wall"), (False, "cpu")):
            tries = []
            for k in range(max(1, a.repeat // 2)):
                out = Path(tmp) / f"stages-{plots}-{clock}-{k}"
                r = subprocess.run(
                    [py, "-c", _STAGES, a.scenario, str(out), "1" if plots else "0", clock],
                    check=True,
                    capture_output=True,
                    text=True,
                    cwd=ROOT,
                )
                tries.append(json.loads(r.stdout.strip().splitlines()[-1]))
            med = {k: statistics.median(t[k] for t in tries) for k in tries[0]}
            over = med["imports"] + med["build"] + med["write"]
            print(
                f"drilltwin run ({'plots' if plots else 'no plots'}, {clock}): "
                f"imports {med['imports']:.3f} s, "
                f"scenario + twin {med['build']:.3f} s, run {med['run']:.3f} s, "
                f"writing {med['write']:.3f} s; overhead besides the run {over:.3f} s "
                "(target ≤ 1 s)"
            )
        whole = []
        for k in range(max(1, a.repeat // 2)):
            out = Path(tmp) / f"cli-{k}"
            t0 = time.perf_counter()
            subprocess.run(
                [py, "-m", "server.cli", "run", a.scenario, "--out", str(out), "--quiet"],
                check=True,
                capture_output=True,
                cwd=ROOT,
            )
            wall = time.perf_counter() - t0
            run_s = json.loads((out / "summary.json").read_text())["wall_time_s"]
            whole.append((wall, wall - run_s))
        w = statistics.median(x[0] for x in whole)
        o = statistics.median(x[1] for x in whole)
        print(
            f"drilltwin run, whole process   {w:6.3f} s, of which besides Twin.run {o:.3f} s "
            "(interpreter start included)"
        )


if __name__ == "__main__":
    main()
