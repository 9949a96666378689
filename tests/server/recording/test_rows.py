"""The compact binary rows: exact round trip, class table by name, only project classes built."""

from __future__ import annotations

import json
import math
import sqlite3

import msgpack
import numpy as np
import pytest

from server.recording.codec import dumps
from server.recording.rows import DATACLASS, RowDecoder, RowEncoder
from server.recording.store import Recording
from sim_core.supervisor import Mode
from sim_core.twin import Twin
from tests.conftest import _load
from tests.server.recording.test_store import same


@pytest.fixture(scope="module")
def frames():
    twin = Twin(_load("s3-competition-surveys"), seed=3)
    return [twin.step() for _ in range(1200)], twin


def _roundtrip(objs):
    enc = RowEncoder()
    rows = [enc.encode(o) for o in objs]
    table = dict(enc.new_classes())
    dec = RowDecoder(lambda: table)
    return [dec.decode(r) for r in rows], rows


def test_every_frame_and_sample_comes_back_exactly(frames):
    """Consecutive Frames through one encoder (frozen records met again are not re-encoded)."""
    fs, twin = frames
    back, rows = _roundtrip(fs + [twin.meas, twin.info.targets_i])
    assert all(same(a, b) for a, b in zip(back, fs + [twin.meas, twin.info.targets_i], strict=True))
    assert type(back[0].hm_pos_m) is type(fs[0].hm_pos_m)
    # smaller than the JSON rows
    assert sum(map(len, rows)) < 0.5 * sum(len(dumps(f)) for f in fs)


def test_odd_values_come_back(frames):
    values = [
        math.nan,
        -math.inf,
        (1, (2.5, "x")),
        {"a": [np.float32(1.5), np.int64(-3), np.bool_(True)]},
        {3: "int key", (1, 2): "tuple key"},
        np.arange(6, dtype=np.int16).reshape(2, 3),
        np.array([math.nan, 1e-300]),
        Mode.TAG_ROCK,
        b"\x00raw",
    ]
    back, _ = _roundtrip(values)
    assert all(same(a, b) for a, b in zip(back, values, strict=True))


def test_rows_are_built_back_by_field_name(frames):
    """A row written when the class had a field it has lost, and lacked one it gained since
    (with a default): built back by name, the new field at its default."""
    fs, _ = frames
    g = fs[-1].guidance[0]
    enc = RowEncoder()
    enc.encode(g)
    ((cid, (ref, names)),) = enc.new_classes()
    old_names = [n for n in names if n != "tool_face_std_rad"] + ["gone"]
    values = [getattr(g, n) for n in names if n != "tool_face_std_rad"] + ["dropped"]
    old = RowEncoder()._pack(msgpack.ExtType(DATACLASS, RowEncoder().encode([cid, *values])))
    back = RowDecoder(lambda: {cid: (ref, old_names)}).decode(old)
    assert type(back) is type(g) and math.isnan(back.tool_face_std_rad)
    assert back.dls_required_rad_m == g.dls_required_rad_m and back.target_i == g.target_i


def test_only_project_classes_are_built():
    bad = msgpack.packb(msgpack.ExtType(DATACLASS, msgpack.packb([0, ["true"]])))
    with pytest.raises(ValueError, match="outside this project"):
        RowDecoder(lambda: {0: ("subprocess:Popen", ["args"])}).decode(bad)
    with pytest.raises(ValueError, match="not in the recording's class table"):
        RowDecoder(dict).decode(bad)


def test_a_version_1_recording_still_opens(tmp_path, frames):
    fs, twin = frames
    path = tmp_path / "v1.sqlite"
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    con.execute(
        "CREATE TABLE frames(seq INTEGER PRIMARY KEY, t_s REAL NOT NULL, "
        "utc_s REAL, wall_utc_s REAL NOT NULL, data TEXT NOT NULL)"
    )
    con.execute(
        "CREATE TABLE samples(seq INTEGER PRIMARY KEY, source TEXT NOT NULL, "
        "t_s REAL NOT NULL, utc_s REAL, wall_utc_s REAL NOT NULL, data TEXT NOT NULL)"
    )
    meta = {"schema_version": "1", "created_utc_s": "0.0", "run": json.dumps({"seed": 3})}
    meta["info"] = dumps(twin.info)
    con.executemany("INSERT INTO meta VALUES (?, ?)", meta.items())
    con.executemany(
        "INSERT INTO frames(t_s, utc_s, wall_utc_s, data) VALUES (?,?,?,?)",
        [(f.t_s, f.t_s, 0.0, dumps(f)) for f in fs[:100]],
    )
    con.commit()
    con.close()
    with Recording(path) as r:
        assert r.schema_version == 1
        assert all(same(a, b) for a, b in zip(r.frames(), fs[:100], strict=True))
