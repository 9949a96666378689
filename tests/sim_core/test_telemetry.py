"""The Frame is defined once: one flattening rule gives its time-series row."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sim_core.telemetry import Frame, TruthRecord, flatten, frame_columns
from tests.golden.record import ROOT


def _surveyed_rows():
    from sim_core.config import load_scenario
    from sim_core.twin import Twin

    sc = load_scenario(ROOT / "scenarios" / "s3-competition-surveys.yaml")
    result = Twin(sc, seed=3).run()
    return result, result.rows


def test_every_frame_field_has_a_description():
    for cls in (Frame, TruthRecord):
        for f in dataclasses.fields(cls):
            assert f.metadata.get("doc"), f"{cls.__name__}.{f.name} has no description"


def test_every_frame_field_is_a_column_of_the_time_series():
    result, rows = _surveyed_rows()
    cols = frame_columns(rows)
    for f in dataclasses.fields(Frame):
        assert any(c == f.name or c.startswith(f.name + "_") for c in cols), f.name
    # the events of a run with surveys reach the table
    assert any(c.startswith("survey_station_md_m") for c in cols)
    assert any(c.startswith("transitions_1_to_mode") for c in cols)
    assert any(c.startswith("targets_passed_1_estimate_3_") for c in cols)


def test_flattening_names_vectors_records_and_lists_by_one_rule():
    result, _ = _surveyed_rows()
    f = next(fr for fr in result.frames if fr.transitions and fr.truth is not None)
    row = flatten(f)
    assert row["est_pos_i_x"] == f.est_pos_i[0] and row["est_euler_psi"] == f.est_euler[2]
    assert row["truth_wob_n"] == f.truth.wob_n and row["truth_pos_i_z"] == f.truth.pos_i[2]
    assert row["transitions_1_to_mode"] == f.transitions[0].to_mode
    g = f.guidance[1]
    assert row["guidance_2_dls_required_deg_m"] == g.dls_required_deg_m
    assert row["on_bottom"] in (0, 1) and row["terminated"] in (0, 1)
    none_field = next(fr for fr in result.frames if fr.phi_ref is None)
    assert math.isnan(flatten(none_field)["phi_ref"])
    assert all(not isinstance(v, (list, tuple, np.ndarray, dict)) for v in row.values())
