"""A run's files: summary.json, timeseries.csv, the deliverables (survey.csv, report.html)."""

from __future__ import annotations

import csv
import json

import pytest

from server.outputs.run_files import write_outputs
from sim_core.telemetry import frame_columns
from tests.conftest import surveyed_run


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
