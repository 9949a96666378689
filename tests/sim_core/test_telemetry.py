"""The Frame is defined once: one flattening rule gives its time-series row."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sim_core.telemetry import Frame, TruthRecord, flatten, flatten_columns, frame_columns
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


def _plain_flatten(record) -> dict:
    """The flattening rule written plainly (one isinstance test after another), to hold
    `flatten`'s per-type dispatch to: the same columns, in the same order, of the same values
    and types."""
    out: dict = {}

    def into(prefix, v, parts):
        if v is None:
            out[prefix] = math.nan
        elif isinstance(v, np.ndarray) and v.ndim == 1:
            out.update(zip(names(prefix, parts, len(v)), v.tolist(), strict=True))
        elif isinstance(v, bool | np.bool_):
            out[prefix] = int(v)
        elif isinstance(v, list):
            for k, item in enumerate(v, start=1):
                into(f"{prefix}_{k}", item, None)
        elif isinstance(v, np.ndarray | tuple):
            out.update(zip(names(prefix, parts, len(v)), v, strict=True))
        elif dataclasses.is_dataclass(v):
            rec(prefix, v)
        else:
            out[prefix] = v

    def names(prefix, parts, n):
        return [f"{prefix}_{k}" for k in (parts if parts and len(parts) == n else range(n))]

    def rec(prefix, r):
        for f in dataclasses.fields(r):
            key = f"{prefix}_{f.name}" if prefix else f.name
            v = getattr(r, f.name)
            if type(v) in (float, int, str):
                out[key] = v
            else:
                into(key, v, f.metadata.get("parts"))

    rec("", record)
    return out


def _same(a, b) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):  # a row of a matrix field (`zip` over its first axis)
        return np.array_equal(a, b, equal_nan=True)
    return a == b or (a != a and b != b)


def test_flatten_keeps_the_plain_rule_on_every_frame_of_a_run():
    result, rows = _surveyed_rows()
    kinds = set()
    for frame, row in zip(result.frames, rows, strict=True):
        want = _plain_flatten(frame)
        assert list(row) == list(want), f"columns differ at t = {frame.t_s} s"
        bad = [k for k in want if not _same(row[k], want[k])]
        assert not bad, f"values differ at t = {frame.t_s} s: {bad[:5]}"
        kinds.update(type(v) for v in row.values())
    # the run exercises every kind of value a row holds
    assert {float, int, str, np.float64} <= kinds


def _by_rows(rows: list[dict]) -> dict[str, tuple[list[int], list]]:
    """The rows as columns: per column, the rows that have it and their values."""
    out: dict[str, tuple[list[int], list]] = {k: ([], []) for k in frame_columns(rows)}
    for i, r in enumerate(rows):
        for k, v in r.items():
            out[k][0].append(i)
            out[k][1].append(v)
    return out


def _assert_columns_are_the_rows(records: list) -> None:
    cols = flatten_columns(records)
    want = _by_rows([flatten(r) for r in records])
    assert list(cols) == list(want)  # the same columns in the same order
    for k, (rows, values) in want.items():
        c = cols[k]
        assert c.rows.tolist() == rows, k
        assert len(c.values) == len(values) and all(map(_same, c.values, values)), k
        assert c.types == {type(v) for v in values}, k


def test_the_columns_are_the_rows_of_every_frame_of_a_run():
    result, _ = _surveyed_rows()
    frames = result.frames
    _assert_columns_are_the_rows(frames)
    # and of a part of it whose first frames have no truth, guidance of other lengths, a
    # bool where a float was, a list of values of two types and arrays of two lengths: the
    # columns that only later frames have come after the first frame's, as in the rows
    odd = [
        dataclasses.replace(frames[0], truth=None, guidance=[], phi_ref=True, est_bias=np.zeros(3)),
        dataclasses.replace(frames[1], transitions=[1.5, frames[1].guidance[0]]),
        *frames[2:400],
    ]
    _assert_columns_are_the_rows(odd)
    assert flatten_columns([]) == {}
