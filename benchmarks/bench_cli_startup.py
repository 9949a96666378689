"""Start-up cost of the `drilltwin` command: `--help`, the imports of each subcommand, and the
overhead of `drilltwin run` besides the run itself.

    python benchmarks/bench_cli_startup.py [--repeat 5] [--scenario s3-competition-noisy.yaml] [--before DIR]

Every figure comes from a fresh interpreter (`sys.executable`), as a user's shell would start
one; the median of `--repeat` tries is printed, in wall-clock time and in CPU time (user +
system, of the process and of the child it forks to write the time series; less sensitive to a
loaded machine). `drilltwin run` is split into its stages as `server.cli.cmd_run` does them:
imports, loading the scenario and building the twin, the run (`Twin.run`), writing the files
(with and without the plots), and the whole process.

`--before DIR` measures a checkout of older code (its files, `PYTHONPATH=DIR`) the same way, in the
same run, and prints it beside; without it the figures recorded in `BEFORE` are printed there.
"""

from __future__ import annotations

import argparse
import json
import os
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

#: this script's figures (wall s, CPU s) for the code before the time series went by columns
#: to polars and the run stopped importing scipy.stats (22dfc9f), S3 noisy seed 1, `--repeat 3
#: --before <its checkout>` on the two shared cores (load average 0.1-2); printed beside
#: today's when `--before` is not given
BEFORE: dict[str, tuple[float, float | None]] = {
    "python -c pass": (0.109, 0.108),
    "drilltwin --help": (0.319, 0.285),
    "imports of `run` (over python)": (1.899, 2.292),
    "imports of `serve` (over python)": (4.411, 4.801),
    "run (plots): imports": (2.624, 3.093),
    "run (plots): scenario + twin": (1.921, 1.124),
    "run (plots): the run": (7.881, 8.216),
    "run (plots): writing": (9.821, 10.483),
    "run (plots): besides the run": (14.365, 14.7),
    "run (no plots): imports": (1.666, 1.987),
    "run (no plots): scenario + twin": (1.034, 1.171),
    "run (no plots): the run": (6.886, 5.304),
    "run (no plots): writing": (9.698, 10.743),
    "run (no plots): besides the run": (12.398, 13.9),
    "drilltwin run, whole process": (22.913, 27.905),
    "  of which besides Twin.run": (14.16, None),
}

_STAGES = """
import inspect, json, resource, sys, time

def clock():
    if sys.argv[4] == "wall":
        return time.perf_counter()
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime

t0 = clock()
from server.outputs.console import print_summary
from server.outputs.run_files import write_outputs
from sim_core.config import load_scenario
from sim_core.twin import Twin
t1 = clock()
sc = load_scenario(sys.argv[1])
twin = Twin(sc)
t2 = clock()
result = twin.run()
t3 = clock()
how = {"concurrent": True} if "concurrent" in inspect.signature(write_outputs).parameters else {}
write_outputs(result, __import__("pathlib").Path(sys.argv[2]), plots=sys.argv[3] == "1", scenario=sc, **how)
t4 = clock()
print(json.dumps({"imports": t1 - t0, "build": t2 - t1, "run": t3 - t2, "write": t4 - t3}))
"""


#: the writing taken apart, one piece after another in one process (CPU s)
_PIECES = """
import json, sys, time
from pathlib import Path
from server.outputs import run_files
from server.outputs.timeseries import table_of_columns
from sim_core.telemetry import flatten_columns
from server.outputs.end_of_well import write_report
from server.outputs.plots import write_plots
from server.outputs.survey_files import write_survey
from sim_core.config import load_scenario
from sim_core.twin import Twin
sc = load_scenario(sys.argv[1])
result = Twin(sc).run()
out = Path(sys.argv[2])
out.mkdir(parents=True)
got = {}
def piece(name, fn):
    t = time.process_time()
    v = fn()
    got[name] = time.process_time() - t
    return v
piece("polars imported", lambda: __import__("polars"))
cols = piece("the Frames as columns (flatten_columns)", lambda: flatten_columns(result.frames))
piece("timeseries.csv from them (polars)", lambda: table_of_columns(cols, len(result.frames)).write_csv(out / "t.csv", line_terminator="\\r\\n"))
piece("summary.json, scenario.json", lambda: (run_files.dump_json(result.summary, out / "s.json"), sc.model_dump_json(indent=2)))
piece("matplotlib imported", lambda: __import__("matplotlib.figure"))
piece("path.png, drilling.png", lambda: write_plots(result, out))
piece("survey.csv", lambda: write_survey(result, out / "survey.csv"))
piece("report.html (the PNGs above inlined)", lambda: write_report(result, out / "r.html", plot_dir=out))
print(json.dumps(got))
"""


def pieces(root: Path, scenario: str, tmp: Path) -> dict[str, float]:
    """CPU seconds of each piece of the writing, one after another (`_PIECES`)."""
    r = subprocess.run(
        [sys.executable, "-c", _PIECES, scenario, str(tmp / "pieces")],
        check=True,
        capture_output=True,
        text=True,
        cwd=root,
        env=_env(root),
    )
    return json.loads(r.stdout.strip().splitlines()[-1])


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _env(root: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(root)}


def _wall_cpu(cmd: list[str], root: Path) -> tuple[float, float]:
    c0, t0 = _children_cpu(), time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, cwd=root, env=_env(root))
    return time.perf_counter() - t0, _children_cpu() - c0


def median_wall(cmd: list[str], repeat: int, root: Path = ROOT) -> tuple[float, float]:
    """Median wall time and median CPU time (user + system) of `cmd`, s."""
    tries = [_wall_cpu(cmd, root) for _ in range(repeat)]
    return statistics.median(t[0] for t in tries), statistics.median(t[1] for t in tries)


def stages(root: Path, scenario: str, plots: bool, clock: str, tries: int, tmp: Path) -> dict:
    """Median seconds of each stage of `drilltwin run` (imports, build, run, write)."""
    got = []
    for k in range(tries):
        out = tmp / f"stages-{plots}-{clock}-{k}"
        r = subprocess.run(
            [sys.executable, "-c", _STAGES, scenario, str(out), "1" if plots else "0", clock],
            check=True,
            capture_output=True,
            text=True,
            cwd=root,
            env=_env(root),
        )
        got.append(json.loads(r.stdout.strip().splitlines()[-1]))
    return {k: statistics.median(t[k] for t in got) for k in got[0]}


def measure(root: Path, scenario: str, repeat: int) -> dict[str, tuple[float, float | None]]:
    """Every figure of the table for the code in `root`: (wall s, CPU s)."""
    py = sys.executable
    fig: dict[str, tuple[float, float | None]] = {}
    bare = median_wall([py, "-c", "pass"], repeat, root)
    fig["python -c pass"] = bare
    fig["drilltwin --help"] = median_wall([py, "-m", "server.cli", "--help"], repeat, root)
    for name, stmt in SUBCOMMAND_IMPORTS.items():
        t, c = median_wall([py, "-c", stmt], repeat, root)
        fig[f"imports of `{name}` (over python)"] = (t - bare[0], c - bare[1])
    tries = max(1, repeat // 2)
    with tempfile.TemporaryDirectory() as tmp:
        for plots in (True, False):
            w, c = (stages(root, scenario, plots, k, tries, Path(tmp)) for k in ("wall", "cpu"))
            label = "plots" if plots else "no plots"
            for key, name in (("imports", "imports"), ("build", "scenario + twin")):
                fig[f"run ({label}): {name}"] = (w[key], c[key])
            fig[f"run ({label}): the run"] = (w["run"], c["run"])
            fig[f"run ({label}): writing"] = (w["write"], c["write"])
            fig[f"run ({label}): besides the run"] = (
                w["imports"] + w["build"] + w["write"],
                c["imports"] + c["build"] + c["write"],
            )
        whole = []
        for k in range(tries):
            out = Path(tmp) / f"cli-{k}"
            c0, t0 = _children_cpu(), time.perf_counter()
            subprocess.run(
                [py, "-m", "server.cli", "run", scenario, "--out", str(out), "--quiet"],
                check=True,
                capture_output=True,
                cwd=root,
                env=_env(root),
            )
            wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
            run_s = json.loads((out / "summary.json").read_text())["wall_time_s"]
            whole.append((wall, cpu, wall - run_s))
        fig["drilltwin run, whole process"] = (
            statistics.median(x[0] for x in whole),
            statistics.median(x[1] for x in whole),
        )
        fig["  of which besides Twin.run"] = (statistics.median(x[2] for x in whole), None)
    return fig


def _cell(v: tuple[float, float | None] | None) -> str:
    if v is None:
        return f"{'–':>17}"
    wall, cpu = v
    return f"{wall:7.3f}" + (f" ({cpu:6.3f})" if cpu is not None else " " * 9)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "s3-competition-noisy.yaml"))
    ap.add_argument("--before", type=Path, help="a checkout of older code to measure beside")
    a = ap.parse_args()
    scenario = str(Path(a.scenario).resolve())
    before = measure(a.before.resolve(), scenario, a.repeat) if a.before else BEFORE
    now = measure(ROOT, scenario, a.repeat)
    print(f"{Path(scenario).name}: wall s (CPU s: user + system, the forked writer's included)")
    head = f"before ({a.before})" if a.before else "before (recorded)"
    print(f"{'':36} {head:>17}  {'now':>17}   target")
    targets = {
        "drilltwin --help": "≤ 0.3 s",
        "run (plots): besides the run": "≤ 1 s",
        "run (no plots): besides the run": "≤ 1 s",
    }
    for key, v in now.items():
        print(f"{key:36} {_cell(before.get(key))}  {_cell(v)}   {targets.get(key, '')}")
    with tempfile.TemporaryDirectory() as tmp:
        print("the writing piece by piece, now, one after another (CPU s):")
        for name, c in pieces(ROOT, scenario, Path(tmp)).items():
            print(f"  {name:44} {c:6.3f}")


if __name__ == "__main__":
    main()
