"""timeseries.csv reads back as the Frames' rows: every float bit for bit, the integers, the
texts and the empty cells where a tick has no such column."""

from __future__ import annotations

import csv
import dataclasses
import math
import struct

import numpy as np

from server.outputs.timeseries import write_timeseries_csv
from sim_core.telemetry import flatten, frame_columns
from tests.conftest import surveyed_run


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def _cell_holds(cell: str, v) -> bool:
    """The text `cell` reads back as the row's value `v` (a float to the same 64 bits)."""
    if isinstance(v, str):
        return cell == v
    if isinstance(v, int | np.integer):
        return cell == str(v)
    if isinstance(v, float | np.floating):
        got = float(cell)
        return _bits(got) == _bits(float(v)) or (math.isnan(got) and math.isnan(v))
    return cell == str(v)  # anything else: as the csv module writes it


def _read(path) -> list[list[str]]:
    with path.open(newline="") as fh:
        return list(csv.reader(fh))


def _assert_reads_back(frames, path) -> None:
    rows = [flatten(f) for f in frames]
    table = _read(path)
    cols = frame_columns(rows)
    assert table[0] == cols
    assert len(table) == len(rows) + 1
    for i, (row, line) in enumerate(zip(rows, table[1:], strict=True)):
        assert len(line) == len(cols)
        for k, cell in zip(cols, line, strict=True):
            if k not in row:
                assert cell == "", (i, k, cell)
            else:
                assert _cell_holds(cell, row[k]), (i, k, cell, row[k])


def test_the_time_series_reads_back_as_the_rows_bit_for_bit(tmp_path):
    r = surveyed_run()
    path = tmp_path / "t.csv"
    write_timeseries_csv(r.frames, path)
    _assert_reads_back(r.frames, path)
    raw = path.read_bytes()
    assert raw.count(b"\r\n") == len(r.frames) + 1  # rows end with CR LF, as before


def test_cells_of_every_kind_read_back(tmp_path):
    f = surveyed_run().frames[5]
    odd = [
        dataclasses.replace(
            f,
            t_s=5e-324,  # the smallest subnormal
            hm_pos_m=-0.0,
            td_rpm=math.inf,
            wob_n=1e-8,
            imu_phi=1.7976931348623157e308,
            imu_theta=0.1 + 0.2,
            imu_psi=np.float64(1e16),
            reason='a text, with "quotes"\nand a line break',
            ctrl_status="",
            survey_count=2**70,  # beyond 64 bits
            survey_stage="settle",  # a text where the other ticks have None (nan)
        ),
        f,
    ]
    path = tmp_path / "t.csv"
    write_timeseries_csv(odd, path)
    _assert_reads_back(odd, path)
    line = _read(path)[1]
    head = _read(path)[0]
    assert line[head.index("survey_count")] == str(2**70)
    assert line[head.index("t_s")] == "5e-324"
    assert _read(path)[2][head.index("survey_stage")] == "nan"  # None in a text column


def test_no_frames_no_rows(tmp_path):
    write_timeseries_csv([], tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_text() == ""
