"""Minimum-curvature surveys.

A published worked example (`test_published_worked_example`, cited there) plus independent
constructions where the exact answer is known in closed form — minimum curvature is exact on
any constant-curvature arc:
(a) a circular arc in a vertical plane (positions R·(1 − cos θ), R·sin θ);
(b) random 3-D circular arcs built by rotating the start tangent about a fixed axis ⟂ to it
    (Rodrigues), any start direction, curvature and length (hypothesis);
plus the straight-hole limit (RF → 1) and hand-checkable single intervals.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_core.frames import inclination_azimuth, tangent_from_inclination_azimuth
from sim_core.survey import (
    SurveyStation,
    dls_rad_m,
    dogleg_angles,
    minimum_curvature,
    parse_survey_csv,
    project_station_to_bit,
    project_to_bit,
    ratio_factor,
    survey_csv_string,
    survey_table,
)


def rodrigues(v, axis, ang):
    axis = axis / np.linalg.norm(axis)
    return (
        v * math.cos(ang)
        + np.cross(axis, v) * math.sin(ang)
        + axis * (axis @ v) * (1.0 - math.cos(ang))
    )


def stations_from_tangents(mds, tangents):
    out = []
    for md, t in zip(mds, tangents, strict=True):
        inc, az = inclination_azimuth(t)
        out.append(SurveyStation(md, inc, az))
    return out


def test_published_worked_example():
    # DrillingFormulas.com, "Minimum Curvature Method" (worked example; the page names Lyons,
    # "Formulas and Calculations for Drilling, Production and Workover", 2nd ed., as its
    # reference): survey 1 at 3500 ft, inclination 15°, azimuth 20°; survey 2 at 3600 ft,
    # 25°, 45°. Published: dogleg β = 0.22605 rad = 12.95°, North 27.22 ft, East 19.45 ft,
    # TVD 94.01 ft. (The page prints RF = 1.00408, which does not follow from its own β:
    # (2/β)·tan(β/2) = 1.00428, and only 1.00428 reproduces its North/East/TVD to the
    # printed digits — 1.00408 would give North 27.21 ft.) Units are feet throughout; the
    # method is unit-free.
    s = [
        SurveyStation(3500.0, math.radians(15.0), math.radians(20.0)),
        SurveyStation(3600.0, math.radians(25.0), math.radians(45.0)),
    ]
    beta = dogleg_angles(s)[0]
    assert beta == pytest.approx(0.22605, abs=5e-6)
    assert math.degrees(beta) == pytest.approx(12.95, abs=5e-3)
    assert float(ratio_factor(beta)) == pytest.approx(1.00428, abs=5e-6)
    d = minimum_curvature(s)[1]
    assert d[0] == pytest.approx(27.22, abs=5e-3)  # north
    assert d[1] == pytest.approx(19.45, abs=5e-3)  # east
    assert d[2] == pytest.approx(94.01, abs=5e-3)  # TVD
    assert dls_rad_m(s)[0] * 100.0 == pytest.approx(beta, rel=1e-12)  # per 100 ft


def test_vertical_plane_arc_is_exact():
    # build from vertical towards azimuth 30° at R = 1.32 m (thesis safety radius)
    r, az = 1.32, math.radians(30)
    s = np.linspace(0.0, 0.6, 13)
    th = s / r
    stations = [SurveyStation(float(si), float(ti), az) for si, ti in zip(s, th, strict=True)]
    pos = minimum_curvature(stations)
    horiz = r * (1.0 - np.cos(th))
    expected = np.stack([horiz * math.cos(az), horiz * math.sin(az), r * np.sin(th)], axis=1)
    np.testing.assert_allclose(pos, expected, atol=1e-9)
    np.testing.assert_allclose(dls_rad_m(stations), 1.0 / r, rtol=1e-9)
    np.testing.assert_allclose(dogleg_angles(stations), 0.05 / r, rtol=1e-9)


@settings(max_examples=200, deadline=None)
@given(
    inc=st.floats(0.0, math.pi * 0.8),
    az=st.floats(0.0, 2 * math.pi),
    ax_ang=st.floats(0.0, 2 * math.pi),
    k=st.floats(1e-6, 5.0),
    length=st.floats(0.01, 2.0),
    n=st.integers(2, 12),
    start=st.tuples(*[st.floats(-10.0, 10.0)] * 3),
)
def test_random_3d_circular_arc_is_exact(inc, az, ax_ang, k, length, n, start):
    t0 = tangent_from_inclination_azimuth(inc, az)
    a = np.array([1.0, 0.0, 0.0]) if abs(t0[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = a - (a @ t0) * t0
    e1 /= np.linalg.norm(e1)
    axis = math.cos(ax_ang) * e1 + math.sin(ax_ang) * np.cross(t0, e1)  # ⟂ t0
    length = min(length, 0.9 * 2 * math.pi / k)  # keep every interval below a half turn
    s = np.linspace(0.0, length, n)
    if np.any(np.diff(s) * k >= 0.95 * math.pi):
        return
    tangents = [rodrigues(t0, axis, k * si) for si in s]
    n_vec = np.cross(axis, t0)  # bend direction at the start
    expected = [
        np.array(start) + math.sin(k * si) / k * t0 + (1 - math.cos(k * si)) / k * n_vec for si in s
    ]
    stations = stations_from_tangents(s, tangents)
    pos = minimum_curvature(stations, start)
    np.testing.assert_allclose(pos, np.array(expected), atol=1e-9)
    # the inclination of a near-vertical tangent (acos) carries ~1e-8 rad of rounding, so the
    # dogleg angles are checked to an absolute 1e-7 rad
    np.testing.assert_allclose(dogleg_angles(stations), k * np.diff(s), rtol=1e-6, atol=1e-7)
    if k * (s[1] - s[0]) > 1e-3:
        np.testing.assert_allclose(dls_rad_m(stations), k, rtol=1e-6)


def test_straight_hole_and_ratio_factor_limit():
    t_inc, t_az = math.radians(25), math.radians(300)
    stations = [SurveyStation(md, t_inc, t_az) for md in (0.0, 0.1, 0.35, 1.0)]
    pos = minimum_curvature(stations, (1.0, 2.0, 3.0))
    t = tangent_from_inclination_azimuth(t_inc, t_az)
    np.testing.assert_allclose(pos, np.array([1.0, 2.0, 3.0]) + np.outer([0, 0.1, 0.35, 1.0], t))
    assert np.all(dls_rad_m(stations) == 0.0)
    # RF = (2/β)tan(β/2) is continuous through the series switch and → 1
    for b in (0.0, 1e-8, 9.9e-5, 1.01e-4, 1e-2, 1.0, 2.0):
        exact = 1.0 if b == 0.0 else 2.0 / b * math.tan(b / 2.0)
        assert float(ratio_factor(b)) == pytest.approx(exact, rel=1e-14)
    with pytest.raises(ValueError):
        ratio_factor(math.pi)


def test_hand_checked_quarter_turn():
    # vertical to horizontal north over a quarter circle of R = 1: MD π/2 → (1, 0, 1), RF = 4/π
    stations = [SurveyStation(0.0, 0.0, 0.0), SurveyStation(math.pi / 2, math.pi / 2, 0.0)]
    np.testing.assert_allclose(minimum_curvature(stations)[1], [1.0, 0.0, 1.0], atol=1e-12)
    assert dls_rad_m(stations)[0] == pytest.approx(1.0)


def test_projection_to_bit_straight_and_curved():
    p0 = np.array([0.1, 0.0, 0.5])
    inc, az = math.radians(10), math.radians(45)
    np.testing.assert_allclose(
        project_to_bit(p0, inc, az, 0.2), p0 + 0.2 * tangent_from_inclination_azimuth(inc, az)
    )
    last = SurveyStation(0.6, inc, az)
    k, tf = 0.7, 1.0
    bit = project_station_to_bit(last, 0.2, k, tf)
    assert bit.md_m == pytest.approx(0.8)
    # min curvature from the last station to the projected one lands on the same point
    pos = minimum_curvature([last, bit], p0)
    np.testing.assert_allclose(pos[1], project_to_bit(p0, inc, az, 0.2, k, tf), atol=1e-12)
    assert dls_rad_m([last, bit])[0] == pytest.approx(k)


def test_survey_table_and_csv_roundtrip():
    r = 1.32
    s = np.linspace(0.0, 0.5, 6)
    stations = [SurveyStation(float(si), float(si / r), 0.2) for si in s]
    rows = survey_table(stations)
    assert rows[0]["dls_deg_m"] == 0.0
    assert rows[-1]["dls_deg_m"] == pytest.approx(math.degrees(1 / r))
    assert rows[-1]["dls_deg_30m"] == pytest.approx(30 * math.degrees(1 / r))
    assert rows[-1]["tvd_m"] == pytest.approx(r * math.sin(0.5 / r))
    projected = project_station_to_bit(stations[-1], 0.08)
    text = survey_csv_string(
        stations,
        {"well_centre_reference": "rig floor, well centre", "magnetic_declination_deg": 3.1},
        projected=projected,
    )
    for key in (
        "well_centre_reference",
        "magnetic_declination_deg",
        "dip_deg",
        "total_field_nT",
        "error_model",
        "units",
    ):
        assert f"# {key}:" in text
    header, back = parse_survey_csv(text)
    assert header["well_centre_reference"] == "rig floor, well centre"
    assert header["magnetic_declination_deg"] == "3.1"
    assert [b["kind"] for b in back] == ["survey"] * 6 + ["projected"]
    assert list(back[0]) == [
        "md_m",
        "inclination_deg",
        "azimuth_deg",
        "tvd_m",
        "north_m",
        "east_m",
        "dls_deg_m",
        "dls_deg_30m",
        "kind",
    ]
    assert back[-1]["md_m"] == pytest.approx(0.58)
    assert back[-2]["north_m"] == pytest.approx(rows[-1]["north_m"], abs=1e-6)
    # straight projection: last row = previous + 0.08 along the last tangent
    t = stations[-1].tangent_i
    assert back[-1]["tvd_m"] == pytest.approx(back[-2]["tvd_m"] + 0.08 * t[2], abs=2e-6)
