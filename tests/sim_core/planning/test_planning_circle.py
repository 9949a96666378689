"""Circle through three points and the circle path."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_core.planning import (
    circle_path,
    circle_path_from_kickoff,
    circle_through,
)

S1_KICKOFF = np.array([0.0, 0.0, 0.1016])
S1_TARGETS = np.array([(0.0, 0.0, 0.2), (0.05, 0.04, 0.5), (0.15, 0.13, 0.8)])

finite = st.floats(-2.0, 2.0, allow_nan=False)


def _random_rotation(a: float, b: float, c: float) -> np.ndarray:
    ca, sa, cb, sb, cc, sc = (f(x) for x in (a, b, c) for f in (math.cos, math.sin))
    rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rx = np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]])
    return rz @ ry @ rx


@st.composite
def circle_case(draw):
    center = np.array([draw(finite), draw(finite), draw(finite)])
    radius = draw(st.floats(0.05, 20.0))
    rot = _random_rotation(*(draw(st.floats(-math.pi, math.pi)) for _ in range(3)))
    t1 = draw(st.floats(0.0, 2 * math.pi))
    gap1 = draw(st.floats(0.3, 2.5))
    gap2 = draw(st.floats(0.3, 2 * math.pi - gap1 - 0.3))
    angles = [t1, t1 + gap1, t1 + gap1 + gap2]
    u, v = rot[:, 0], rot[:, 1]
    pts = [center + radius * (math.cos(a) * u + math.sin(a) * v) for a in angles]
    return center, radius, rot[:, 2], pts, gap1 + gap2


@settings(max_examples=80, deadline=None)
@given(circle_case())
def test_circle_through_recovers_centre_radius_normal(case):
    center, radius, normal, pts, _ = case
    c = circle_through(*pts)
    assert c.radius_m == pytest.approx(radius, rel=1e-7)
    np.testing.assert_allclose(c.center, center, atol=1e-7 * max(1.0, radius))
    # p1 → p2 → p3 runs counter-clockwise about +normal as constructed
    np.testing.assert_allclose(c.normal, normal, atol=1e-7)
    assert 0.0 < c.collinearity <= math.sqrt(3) / 2 + 1e-12


@settings(max_examples=40, deadline=None)
@given(circle_case())
def test_circle_path_passes_through_points_and_contains_p2(case):
    center, radius, _, pts, arc_angle = case
    path = circle_path(*pts, samples=401)
    np.testing.assert_allclose(path.points_i[0], pts[0], atol=1e-12)
    np.testing.assert_allclose(path.points_i[-1], pts[2], atol=1e-12)
    assert np.min(np.linalg.norm(path.points_i - pts[1], axis=1)) < 1e-9 * max(1.0, radius)
    # every sample on the circle; arc angle is the one through p2 (not the complement)
    np.testing.assert_allclose(np.linalg.norm(path.points_i - center, axis=1), radius, rtol=1e-7)
    assert path.info["arc_angle_rad"] == pytest.approx(arc_angle, abs=1e-7)
    assert path.length_m == pytest.approx(radius * arc_angle, rel=1e-4)
    assert path.info["dls_rad_m"] == pytest.approx(1.0 / radius, rel=1e-7)
    assert path.curvature_at(0.5 * path.length_m) == pytest.approx(1.0 / radius, rel=1e-3)
    assert path.warnings == ()


def test_arc_containing_p2_is_the_long_one_when_needed():
    # p2 on the far side: the arc p1→p2→p3 is 3/2 of the circle, not the short quarter
    p1, p2, p3 = np.array([1.0, 0, 0]), np.array([-1.0, 0, 0]), np.array([0.0, -1, 0])
    path = circle_path(p1, p2, p3)
    assert path.info["arc_angle_rad"] == pytest.approx(1.5 * math.pi)
    assert np.min(np.linalg.norm(path.points_i - p2, axis=1)) < 1e-12


@pytest.mark.parametrize(
    "pts",
    [
        [(0, 0, 0), (0, 0, 1), (0, 0, 2)],
        [(0, 0, 0), (1, 1, 1), (1, 1, 1)],
        [(0, 0, 0), (0.5, 0, 1e-9), (1, 0, 0)],
        [(1, 2, 3), (1, 2, 3), (1, 2, 3)],
    ],
)
def test_collinear_or_coincident_raises(pts):
    with pytest.raises(ValueError, match="collinear|coincide"):
        circle_through(*np.array(pts, dtype=float))


def test_nearly_collinear_warns_with_huge_radius():
    path = circle_path(np.zeros(3), np.array([0.0, 0.001, 0.5]), np.array([0.0, 0.0, 1.0]))
    assert path.info["radius_m"] > 100.0
    assert any("collinear" in w for w in path.warnings)


def test_start_tangent_warning():
    p1, p2, p3 = np.array([1.0, 0, 0]), np.array([0.0, 1, 0]), np.array([-1.0, 0, 0])
    ok = circle_path(p1, p2, p3, start_tangent_i=np.array([0.0, 1.0, 0.0]))
    assert ok.warnings == ()
    off = circle_path(p1, p2, p3, start_tangent_i=np.array([0.2, 1.0, 0.0]))
    assert any("off the hole direction" in w for w in off.warnings)
    assert off.info["start_tangent_dev_rad"] == pytest.approx(math.atan(0.2))


def test_circle_from_kickoff_s1():
    path = circle_path_from_kickoff(S1_KICKOFF, S1_TARGETS, samples=501)
    assert len(path.points_i) == 501
    assert path.info["lead_in"] == "vertical"
    np.testing.assert_allclose(path.points_i[0], S1_KICKOFF)
    for t in S1_TARGETS:
        assert np.min(np.linalg.norm(path.points_i - t, axis=1)) < 1e-9
    # lead-in is straight down
    s_p1 = path.project(S1_TARGETS[0])
    assert s_p1 == pytest.approx(0.2 - 0.1016, abs=1e-9)
    np.testing.assert_allclose(path.tangent_at(0.5 * s_p1), [0, 0, 1], atol=1e-12)
    # S1's circle leaves p1 about 6° off vertical: warned
    assert any("off the hole direction" in w for w in path.warnings)
    assert 0.5 < path.info["dls_rad_m"] < 1.0


def test_circle_from_kickoff_slanted_lead_in():
    targets = S1_TARGETS + np.array([0.01, 0.0, 0.0])
    path = circle_path_from_kickoff(S1_KICKOFF, targets)
    assert path.info["lead_in"] == "straight"
    np.testing.assert_allclose(path.points_i[0], S1_KICKOFF)


@pytest.mark.parametrize("n", [2, 4])
def test_circle_from_kickoff_needs_three_targets(n):
    targets = np.array([(0.01 * i, 0.0, 0.2 + 0.1 * i) for i in range(n)])
    with pytest.raises(ValueError, match=f"exactly 3 targets, got {n}"):
        circle_path_from_kickoff(S1_KICKOFF, targets)
