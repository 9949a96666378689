"""A run's files: summary.json, timeseries.csv, the deliverables (survey.csv, report.html)."""

from __future__ import annotations

import ast
import csv
import json
import multiprocessing
import os
import pickle
import subprocess
import sys
import threading

import pytest

from server.outputs import run_files
from server.outputs.run_files import write_outputs, write_timeseries_csv
from sim_core.telemetry import frame_columns
from tests.conftest import ROOT, surveyed_run


def test_write_outputs_writes_the_deliverables(tmp_path):
    r = surveyed_run()
    files = write_outputs(r, tmp_path, plots=False)
    names = {f.name for f in files}
    assert {"survey.csv", "report.html", "summary.json", "timeseries.csv"} <= names
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert page.count("data:image/png;base64,") == 3
    g = r.summary["guidance_at_targets"]
    assert [e["target"] for e in g] == [0, 1, 2]
    later = g[0]["estimate"][1]
    assert later["bha_dls_deg_m"] == pytest.approx(r.summary["bha_dls_deg_m"])
    assert {"estimate", "truth", "survey"} <= set(g[-1])


def test_summary_and_timeseries_hold_the_run(tmp_path):
    r = surveyed_run()
    write_outputs(r, tmp_path, plots=False, scenario=r.scenario)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["score_estimated"] == pytest.approx(r.summary["score_estimated"], rel=1e-12)
    with (tmp_path / "timeseries.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(r.rows)
    assert list(rows[0]) == frame_columns(r.rows)  # the union of every tick's columns
    assert float(rows[-1]["t_s"]) == pytest.approx(r.rows[-1]["t_s"])
    sc = json.loads((tmp_path / "scenario.json").read_text())
    assert sc["name"] == r.scenario.name


@pytest.mark.parametrize(("jit", "kernel"), [("1", "numba"), ("0", "casadi")])
def test_summary_json_says_which_nmpc_path_ran(tmp_path, monkeypatch, jit, kernel):
    from sim_core.config import scenario_from_dict
    from sim_core.kernels import JIT_ENV
    from sim_core.twin import Twin

    if jit == "1":
        pytest.importorskip("numba", reason="the compiled path needs numba (extra 'fast')")
    monkeypatch.setenv(JIT_ENV, jit)
    sc = scenario_from_dict(
        {
            "targets": [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5], [0.20, 0.05, 0.8]],
            "controller": {"kind": "nmpc"},
            "max_sim_time_s": 2.0,
        }
    )
    write_outputs(Twin(sc).run(), tmp_path, plots=False)
    assert json.loads((tmp_path / "summary.json").read_text())["controller_kernel"] == kernel


def _files(d) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def _forks_here() -> bool:
    """This platform forks the time series' child in a fresh interpreter."""
    return (
        run_files.usable_cpus() > 1
        and sys.platform != "darwin"
        and "fork" in multiprocessing.get_all_start_methods()
    )


#: in a fresh interpreter (polars not loaded, so it may fork): the pickled run's files written
#: with the time series in a child (`concurrent`); prints whether it forked, this process's id
#: and the files listed (or the exception raised), and notes the time series' writer's id
_CONCURRENT = """
import os, pickle, sys
from pathlib import Path
from server.outputs import run_files
result = pickle.loads(Path(sys.argv[1]).read_bytes())
writer = run_files.write_timeseries_csv
def noting_the_process(frames, path):
    Path(sys.argv[3]).write_text(str(os.getpid()))
    writer(frames, path)
run_files.write_timeseries_csv = noting_the_process
forks = run_files._forking()
try:
    listed = run_files.write_outputs(
        result, Path(sys.argv[2]), plots=sys.argv[4] == "1", scenario=result.scenario, concurrent=True
    )
    print(forks, os.getpid(), [p.name for p in listed])
except Exception as exc:
    print(forks, os.getpid(), repr(type(exc).__name__))
"""


def _concurrent(tmp_path, r, out, plots: bool) -> tuple[bool, bool, object]:
    """write_outputs(r, out, concurrent=True) in a fresh interpreter → (forked, time series
    written by another process, the files' names or the name of the exception raised)."""
    (tmp_path / "run.pickle").write_bytes(pickle.dumps(r))
    pid_file = tmp_path / "writer.pid"
    got = subprocess.run(
        [
            sys.executable,
            "-c",
            _CONCURRENT,
            tmp_path / "run.pickle",
            out,
            pid_file,
            str(int(plots)),
        ],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    forks, pid, outcome = got.stdout.split(maxsplit=2)
    elsewhere = pid_file.exists() and pid_file.read_text() != pid
    return forks == "True", elsewhere, ast.literal_eval(outcome)


def test_concurrent_writing_gives_the_same_files_from_a_child(tmp_path):
    r = surveyed_run()
    one, two = tmp_path / "one", tmp_path / "two"
    listed_one = write_outputs(r, one, plots=True, scenario=r.scenario)
    forked, elsewhere, listed_two = _concurrent(tmp_path, r, two, plots=True)
    assert forked == elsewhere == _forks_here()
    assert listed_two == [p.name for p in listed_one]
    assert [p.name for p in listed_one][:3] == ["summary.json", "timeseries.csv", "scenario.json"]
    a, b = _files(one), _files(two)
    assert a.keys() == b.keys() and len(a) == 7
    a.pop("summary.json"), b.pop("summary.json")  # the same dict, written twice
    assert a == b
    assert (two / "summary.json").read_text() == (one / "summary.json").read_text()


def test_a_failure_in_the_writing_child_is_raised_here(tmp_path):
    r = surveyed_run()
    out = tmp_path / "out"
    (out / "timeseries.csv").mkdir(parents=True)  # cannot be written as a file
    forked, _, raised = _concurrent(tmp_path, r, out, plots=False)
    assert raised == "IsADirectoryError"
    if forked:
        assert (out / "report.html").exists()  # the rest was written meanwhile


def test_no_child_is_forked_on_macos_on_one_cpu_or_with_polars_loaded(monkeypatch):
    forks = "fork" in multiprocessing.get_all_start_methods() and run_files.sys.platform != "darwin"
    with monkeypatch.context() as m:
        m.delitem(sys.modules, "polars", raising=False)
        if forks and run_files.usable_cpus() > 1 and threading.active_count() == 1:
            assert run_files._forking()
    with monkeypatch.context() as m:
        m.setitem(sys.modules, "polars", sys)  # loaded: its threads would not be in a child
        assert not run_files._forking()
    with monkeypatch.context() as m:
        m.setattr(run_files.sys, "platform", "darwin")
        assert not run_files._forking()
    monkeypatch.setattr(run_files, "usable_cpus", lambda: 1)
    assert not run_files._forking()


def test_with_another_thread_running_the_time_series_is_written_here(tmp_path, monkeypatch):
    r = surveyed_run()
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert not run_files._forking()
        pids = []
        writer = run_files.write_timeseries_csv
        monkeypatch.setattr(
            run_files,
            "write_timeseries_csv",
            lambda frames, path: (pids.append(os.getpid()), writer(frames, path)),
        )
        write_outputs(r, tmp_path, plots=False, concurrent=True)
        assert pids == [os.getpid()]
    finally:
        stop.set()
        t.join()
    write_timeseries_csv(r.frames, tmp_path / "here.csv")
    assert (tmp_path / "timeseries.csv").read_bytes() == (tmp_path / "here.csv").read_bytes()
