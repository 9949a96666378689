"""Writing a run's files into one directory: summary.json, the Frame time series
(timeseries.csv), scenario.json, the PNG plots, the definitive survey (survey.csv) and the
end-of-well report (report.html).

The time series (the largest file: every Frame field, one row a tick, `timeseries`) and the rest
(plots and report) do not depend on each other; `write_outputs(..., concurrent=True)` writes the
time series in a forked child process while this one draws, where a second CPU is there, the
platform forks safely (not macOS) and only one thread runs (the command line; polars, which
writes the time series, not yet loaded here: its threads would not be in the child), and one
after the other otherwise. The files are the same either way.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import sys
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np

from server.outputs.end_of_well import write_report
from server.outputs.plots import write_plots
from server.outputs.survey_files import write_survey
from server.outputs.timeseries import write_timeseries_csv
from sim_core.config import Scenario
from sim_core.record import RunResult


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def dump_json(obj, path: Path) -> None:
    """JSON with numpy scalars and arrays converted."""
    path.write_text(json.dumps(obj, indent=2, default=_json_default))


def usable_cpus() -> int:
    """CPUs this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _forking() -> bool:
    """A child is worth forking and safe here: a second CPU to run it on, a platform that forks
    (not macOS, where a forked child of a process that loaded the system's frameworks may
    crash), no other Python thread running and polars not loaded (its thread pool would be
    missing in the child, which could then wait on it forever)."""
    return (
        usable_cpus() > 1
        and sys.platform != "darwin"
        and "fork" in multiprocessing.get_all_start_methods()
        and threading.active_count() == 1
        and "polars" not in sys.modules
    )


def _child_writes(send, write: Callable[[], None]) -> None:
    try:
        write()
    except BaseException as exc:  # handed to the parent, which raises it
        try:
            send.send(exc)
        except Exception:  # an exception that does not pickle: its text
            send.send(RuntimeError(f"{type(exc).__name__}: {exc}"))
        raise SystemExit(1) from None
    send.send(None)


def start_writing(write: Callable[[], None], concurrent: bool) -> Callable[[], None]:
    """Run `write()` in a forked child when `concurrent` and `_forking()` (otherwise at once,
    here); returns `wait()`, which waits for it and raises what it raised."""
    if not (concurrent and _forking()):
        write()
        return lambda: None
    for stream in (sys.stdout, sys.stderr):  # else the child would write their buffers again
        if stream is not None:
            stream.flush()
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_child_writes, args=(send, write), daemon=True)
    child.start()
    send.close()

    def wait() -> None:
        try:
            outcome = recv.recv()
        except EOFError:  # the child died without a word
            outcome = RuntimeError(f"the writing process ended with code {child.exitcode}")
        finally:
            child.join()
            recv.close()
        if outcome is not None:
            raise outcome

    return wait


def write_outputs(
    result: RunResult,
    out: Path,
    plots: bool = True,
    scenario: Scenario | None = None,
    concurrent: bool = False,
) -> list[Path]:
    """Write summary.json, timeseries.csv, scenario.json (with `scenario`), the PNG plots (with
    `plots`), survey.csv and report.html into `out`; returns the files in that order.
    `concurrent`: the time series in a child process meanwhile, where that is safe (see the
    module's note)."""
    out.mkdir(parents=True, exist_ok=True)
    timeseries = out / "timeseries.csv"
    wait = start_writing(lambda: write_timeseries_csv(result.frames, timeseries), concurrent)
    try:
        files = _write_the_rest(result, out, plots, scenario)
    except BaseException:
        with contextlib.suppress(Exception):  # the first failure is the one to report
            wait()
        raise
    wait()
    return [files[0], timeseries, *files[1:]]


def _write_the_rest(
    result: RunResult, out: Path, plots: bool, scenario: Scenario | None
) -> list[Path]:
    """Everything but the time series: summary.json, scenario.json, plots, survey, report."""
    files = [out / "summary.json"]
    dump_json(result.summary, files[0])
    if scenario is not None:
        p = out / "scenario.json"
        p.write_text(scenario.model_dump_json(indent=2))
        files.append(p)
    if plots:
        files.extend(write_plots(result, out))
    files.append(write_survey(result, out / "survey.csv"))
    files.append(write_report(result, out / "report.html", plot_dir=out if plots else None))
    return files
