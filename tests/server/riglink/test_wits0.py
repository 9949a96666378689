"""WITS0 parsing and encoding: frames split anywhere, mixed line ends, garbage and unknown items."""

from __future__ import annotations

import calendar
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from server.riglink.mapping import RigMapping
from server.riglink.wits0 import (
    Wits0Codec,
    Wits0Parser,
    encode_frame,
    parse_date_time,
    wits_date_time,
)

codes = st.sampled_from([f"{r}{i:02d}" for r in ("01", "07") for i in range(7, 21)])  # no date/time
values = st.floats(-1e5, 1e5, allow_nan=False).map(lambda x: f"{x:.6g}")
frames = st.lists(st.dictionaries(codes, values, min_size=1, max_size=8), min_size=1, max_size=5)
garbage = st.text(alphabet="abcxyz &!#.-", max_size=12).filter(
    lambda s: s.strip() not in ("&&", "!!")
)


def _serialise(frame: dict[str, str], eol: str) -> str:
    return eol.join(["&&", *(f"{c}{v}" for c, v in frame.items()), "!!"]) + eol


@settings(max_examples=100, deadline=None)
@given(frames, st.sampled_from(["\r\n", "\n", "\r"]), st.lists(garbage, max_size=3), st.data())
def test_parser_recovers_every_frame_however_the_bytes_arrive(fs, eol, junk, data):
    text = ""
    for k, f in enumerate(fs):
        if k < len(junk) and junk[k].strip():
            text += junk[k] + eol  # garbage between frames
        text += _serialise(f, eol)
    raw = text.encode()
    cuts = sorted(data.draw(st.lists(st.integers(0, len(raw)), max_size=8)))
    parser = Wits0Parser()
    got = []
    for a, b in zip([0, *cuts], [*cuts, len(raw)], strict=True):
        got += parser.feed(raw[a:b])
    got += parser.feed(b"\n")  # a lone CR at the very end needs the next byte to end its line
    assert [g.items for g in got] == fs


def test_parser_survives_a_frame_cut_short_and_stray_terminators():
    p = Wits0Parser()
    out = p.feed(b"!!\r\n&&\r\n0108100\r\n&&\r\n01161.5\r\nnot an item\r\n!!\r\n")
    assert [f.items for f in out] == [{"0116": "1.5"}]
    assert p.broken == 1 and p.garbage == 2


def test_parser_drops_an_endless_line():
    p = Wits0Parser()
    assert p.feed(b"&&\r\n" + b"9" * 10_000) == []
    assert p.feed(b"\r\n01161.0\r\n!!\r\n")[0].items == {"0116": "1.0"}


@given(st.floats(946684800.0, 4102444799.0))  # 2000 … 2099
def test_date_time_round_trip_to_the_millisecond(utc):
    d, t = wits_date_time(utc)
    assert len(d) == 6 and len(t) == 10
    assert abs(parse_date_time(d, t) - utc) <= 0.0005 + 1e-6


def test_date_time_forms_and_rubbish():
    base = calendar.timegm((2026, 5, 14, 13, 57, 0, 0, 0, 0))
    assert parse_date_time("260514", "135700") == base
    assert parse_date_time("20260514", "135700.123") == base + 0.123
    for d, t in (("261314", "135700"), ("2605", "135700"), ("260514", "13:57"), ("xx", "yy")):
        assert parse_date_time(d, t) is None


def test_codec_units_are_configurable_and_unknown_items_ignored():
    codec = Wits0Codec(RigMapping(units={"WOB": "kDN", "BitDepth": "ft"}))
    frames = codec.encode(1.8e9, {"WOB": 25_000.0, "BitDepth": 0.3048, "Inclination": 0.1})
    assert len(frames) == 2  # record 07 first, then 01
    text = b"".join(frames).decode()
    assert "01162.5\r\n" in text and "01081\r\n" in text
    p = Wits0Parser()
    parsed = p.feed(b"".join(frames).replace(b"!!", b"0199 42\r\n!!"))
    assert codec.decode(parsed[0], 0.0) is None  # record 07 alone: no sample yet
    t, v = codec.decode(parsed[1], 0.0)
    assert t == 1.8e9 and math.isclose(v["WOB"], 25_000.0) and math.isclose(v["BitDepth"], 0.3048)
    assert math.isclose(v["Inclination"], 0.1)  # the record-07 values complete the sample
    assert codec.unknown == 2


def test_codec_reports_a_value_that_is_not_a_number():
    codec = Wits0Codec(RigMapping())
    f = Wits0Parser().feed(encode_frame([("0116", "1O.5")]))[0]
    try:
        codec.decode(f, 0.0)
    except ValueError as exc:
        assert "0116" in str(exc) and "WOB" in str(exc)
    else:
        raise AssertionError("expected a ValueError")


def test_frame_without_time_uses_the_receive_time():
    codec = Wits0Codec(RigMapping())
    f = Wits0Parser().feed(encode_frame([("0116", "1.5")]))[0]
    assert codec.decode(f, 123.0)[0] == 123.0
