"""timeseries.csv: every Frame field, one row a tick, written by polars from the Frames' columns.

The columns are `telemetry.flatten_columns` of the Frames: the rows of `telemetry.flatten`, by
columns (the union of the rows' columns, in the order they first appear). A cell holds what
the row holds, written as:

- a float (Python's or numpy's float64) in polars' shortest form that reads back to the same
  float64, bit for bit (`0.1`, `1.0`, `1e-8`, `0.00001`, `1e+16`, `-0.0`, `NaN`, `inf`);
- an integer (a bool is 0 or 1) in decimal;
- a text as it is, quoted when it holds a comma, a quote or a line break, and `""` when empty;
- anything else (a column of mixed types) as the csv module writes it (`str`);
- an empty cell where the tick does not have the column (events, guidance lists).

Rows end with CR LF, as the csv module's do.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sim_core.telemetry import Column, Frame, flatten_columns

if TYPE_CHECKING:
    import polars

_FLOATS = frozenset((float, np.float64))


def _is_int(t: type) -> bool:
    return issubclass(t, int | np.integer) and not issubclass(t, bool | np.bool_)


def _series(name: str, col: Column, n: int) -> polars.Series:
    """The column as a polars Series of `n` rows, null where a row does not have it."""
    import polars as pl

    values, dtype = col.values, pl.String
    if col.types <= _FLOATS:
        values, dtype = np.array(values, dtype=np.float64), pl.Float64
    elif col.types and all(map(_is_int, col.types)):
        try:
            values, dtype = np.array(values, dtype=np.int64), pl.Int64
        except OverflowError:  # beyond 64 bits: as text
            values = [str(v) for v in values]
    elif col.types != {str}:
        values = [str(v) for v in values]  # mixed types: each as the csv module writes it
    if len(col.rows) == n:
        return pl.Series(name, values, dtype=dtype)
    return pl.Series(name, [None] * n, dtype=dtype).scatter(col.rows, values)


def table_of_columns(columns: dict[str, Column], n: int) -> polars.DataFrame:
    """`flatten_columns` of `n` records as a table: one row a record, null where it lacks a
    column."""
    import polars as pl  # a slow import: only when writing the table

    return pl.DataFrame([_series(k, c, n) for k, c in columns.items()])


def timeseries_table(frames: list[Frame]) -> polars.DataFrame:
    """The Frames as a table: one row a Frame, one column a flattened field."""
    return table_of_columns(flatten_columns(frames), len(frames))


def write_timeseries_csv(frames: list[Frame], path: Path) -> None:
    """timeseries.csv of the Frames (see the module's note); an empty file without Frames."""
    if not frames:
        path.write_text("")
        return
    timeseries_table(frames).write_csv(path, line_terminator="\r\n")
