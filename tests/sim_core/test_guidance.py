"""Rig-floor guidance (SPEC §9): DLS required, distances, tool faces, remaining targets."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_core.frames import bit_direction_i, tangent_from_inclination_azimuth
from sim_core.guidance import (
    TargetGuidance,
    arc_to_target,
    bend_direction_from_tool_face,
    bit_direction_jacobian,
    guidance_for_targets,
    high_side_i,
    tool_face_gravity,
    tool_face_magnetic,
)

BHA_DLS = math.radians(43.4)  # thesis §3.4.4, rad/m


def arc_point(p, t, n, k, s):
    """Independent construction: point at arc length s on the constant-curvature arc."""
    if k == 0.0:
        return p + s * t
    return p + math.sin(k * s) / k * t + (1.0 - math.cos(k * s)) / k * n


def ang_diff(a, b):
    """Signed difference of two angles, wrapped to [−π, π)."""
    return (a - b + math.pi) % (2 * math.pi) - math.pi


def random_perp(t, ang):
    """Unit vector ⟂ t at angle `ang` about t from an arbitrary reference."""
    a = np.array([1.0, 0.0, 0.0]) if abs(t[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = a - (a @ t) * t
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(t, e1)
    return math.cos(ang) * e1 + math.sin(ang) * e2


# ----------------------------------------------------------------------------- DLS required
def test_straight_ahead_needs_no_dls():
    p = np.array([0.01, -0.02, 0.1])
    t = tangent_from_inclination_azimuth(math.radians(12), math.radians(40))
    (g,) = guidance_for_targets(p, t, [p + 0.3 * t], BHA_DLS)
    assert g.dls_required_rad_m == 0.0
    assert g.reachable
    assert g.distance_3d_m == pytest.approx(0.3)
    assert g.distance_across_m == 0.0
    assert g.along_hole_m == pytest.approx(0.3)
    assert g.arc_length_m == pytest.approx(0.3)
    assert math.isnan(g.tool_face_rad)


def test_target_on_tangent_circle_needs_inverse_radius():
    # vertical hole at the origin, circle of radius 2 m in the north–down plane, centre (2, 0, 0)
    r = 2.0
    for ang in (0.1, 0.5, 1.0, 2.0):
        target = np.array([r - r * math.cos(ang), 0.0, r * math.sin(ang)])
        (g,) = guidance_for_targets(np.zeros(3), np.array([0.0, 0.0, 1.0]), [target], 1.0)
        assert g.dls_required_rad_m == pytest.approx(1.0 / r, rel=1e-12)
        assert g.dls_required_deg_m == pytest.approx(math.degrees(1.0 / r), rel=1e-12)
        assert g.arc_length_m == pytest.approx(r * ang, rel=1e-12)
        # vertical hole → magnetic tool face: bend north
        assert g.tool_face_mode == "magnetic"
        assert g.tool_face_rad == pytest.approx(0.0, abs=1e-12)
        assert g.reachable == (1.0 / r <= 1.0)


@settings(max_examples=200, deadline=None)
@given(
    inc=st.floats(0.0, math.radians(60)),
    az=st.floats(0.0, 2 * math.pi),
    bend=st.floats(0.0, 2 * math.pi),
    k=st.floats(0.05, 3.0),
    frac=st.floats(0.02, 0.95),
    p=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
)
def test_random_arc_end_point_recovers_curvature_and_bend(inc, az, bend, k, frac, p):
    p = np.array(p)
    t = tangent_from_inclination_azimuth(inc, az)
    n = random_perp(t, bend)
    s = frac * math.pi / k  # less than a half turn
    target = arc_point(p, t, n, k, s)
    arc = arc_to_target(p, t, target)
    assert arc.dls_rad_m == pytest.approx(k, rel=1e-7)
    assert arc.arc_length_m == pytest.approx(s, rel=1e-7)
    np.testing.assert_allclose(arc.bend_dir_i, n, atol=1e-7)
    (g,) = guidance_for_targets(p, t, [target], bha_dls_rad_m=k * 1.001)
    assert g.reachable
    (g2,) = guidance_for_targets(p, t, [target], bha_dls_rad_m=k * 0.99)
    assert not g2.reachable


@settings(max_examples=200, deadline=None)
@given(
    inc=st.floats(0.0, math.radians(60)),
    az=st.floats(0.0, 2 * math.pi),
    d=st.tuples(*[st.floats(-0.5, 0.5)] * 3),
)
def test_tool_face_to_set_brings_the_bit_onto_the_target(inc, az, d):
    d = np.array(d)
    if np.linalg.norm(d) < 1e-3:
        return
    p = np.array([0.05, 0.02, 0.3])
    t = tangent_from_inclination_azimuth(inc, az)
    target = p + d
    (g,) = guidance_for_targets(p, t, [target], BHA_DLS)
    if g.distance_across_m < 1e-6 * g.distance_3d_m:
        return
    # rebuild the bend from the displayed tool face only, then drill the arc
    n = bend_direction_from_tool_face(t, g.tool_face_rad, g.tool_face_mode)
    end = arc_point(p, t, n, g.dls_required_rad_m, g.arc_length_m)
    np.testing.assert_allclose(end, target, atol=1e-9)
    assert g.tool_face_mode == ("magnetic" if inc < math.radians(5) else "gravity")


# ----------------------------------------------------------------------------- tool faces
@pytest.mark.parametrize("az_deg", [0.0, 37.0, 90.0, 200.0, 315.0])
def test_gravity_tool_face_quadrants(az_deg):
    inc, az = math.radians(20), math.radians(az_deg)
    t = tangent_from_inclination_azimuth(inc, az)
    high = tangent_from_inclination_azimuth(inc + math.pi / 2, az)  # up, across the hole
    np.testing.assert_allclose(high_side_i(t), high, atol=1e-12)
    # right, looking down-hole: horizontal, 90° clockwise (seen from above) of the hole azimuth
    right = np.array([math.cos(az + math.pi / 2), math.sin(az + math.pi / 2), 0.0])
    assert ang_diff(tool_face_gravity(t, high), 0.0) == pytest.approx(0.0, abs=1e-12)
    assert ang_diff(tool_face_gravity(t, right), math.pi / 2) == pytest.approx(0.0, abs=1e-12)
    assert ang_diff(tool_face_gravity(t, -high), math.pi) == pytest.approx(0.0, abs=1e-12)
    assert ang_diff(tool_face_gravity(t, -right), 3 * math.pi / 2) == pytest.approx(0.0, abs=1e-12)


def test_gravity_tool_face_right_turns_azimuth_clockwise():
    t = tangent_from_inclination_azimuth(math.radians(30), math.radians(10))
    n = bend_direction_from_tool_face(t, math.pi / 2, "gravity")
    t2 = math.cos(0.01) * t + math.sin(0.01) * n
    az2 = math.atan2(t2[1], t2[0])
    assert az2 > math.radians(10)  # azimuth increases: right turn


def test_gravity_tool_face_undefined_when_vertical():
    assert math.isnan(tool_face_gravity(np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])))


def test_magnetic_tool_face_near_vertical():
    t = tangent_from_inclination_azimuth(math.radians(1), math.radians(123))
    north = np.array([1.0, 0.0, 0.0])
    east = np.array([0.0, 1.0, 0.0])
    assert tool_face_magnetic(north) == pytest.approx(0.0, abs=1e-12)
    assert tool_face_magnetic(east) == pytest.approx(math.pi / 2, abs=1e-12)
    assert tool_face_magnetic(-north) == pytest.approx(math.pi, abs=1e-12)
    assert tool_face_magnetic(-east) == pytest.approx(3 * math.pi / 2, abs=1e-12)
    # a target to the east of a near-vertical hole: magnetic mode, tool face = azimuth of d⊥
    target = np.array([0.0, 0.05, 0.5])
    (g,) = guidance_for_targets(np.zeros(3), t, [target], BHA_DLS)
    d_perp = target - (target @ t) * t
    assert g.tool_face_mode == "magnetic"
    assert g.tool_face_rad == pytest.approx(math.atan2(d_perp[1], d_perp[0]) % (2 * math.pi))
    # hole leaning east, target east: the bend is exactly east
    t_east = tangent_from_inclination_azimuth(math.radians(2), math.pi / 2)
    (g,) = guidance_for_targets(np.zeros(3), t_east, [target], BHA_DLS)
    assert g.tool_face_rad == pytest.approx(math.pi / 2, abs=1e-12)


def test_magnetic_tool_face_matches_roll_near_vertical():
    # SPEC §1: near vertical, roll φ = 0 bends north, φ = π/2 east, i.e. φ equals the MTF
    from sim_core.frames import bit_direction_i

    alpha = math.radians(5.1)
    for phi in (0.0, 0.7, math.pi / 2, 2.5, 4.0):
        d = bit_direction_i(phi, 0.0, 0.0, alpha)  # vertical BHA
        bend = d - np.array([0.0, 0.0, 1.0]) * d[2]
        assert tool_face_magnetic(bend) == pytest.approx(phi % (2 * math.pi), abs=1e-12)


# ----------------------------------------------------------------------------- remaining etc.
def test_remaining_and_passed_and_directions():
    p = np.array([0.0, 0.0, 0.4])
    t = np.array([0.0, 0.0, 1.0])
    targets = [(0.0, 0.0, 0.2), (0.05, 0.04, 0.5), (0.15, 0.13, 0.8)]
    gs = guidance_for_targets(p, t, targets, BHA_DLS)
    assert [g.remaining for g in gs] == [False, True, True]
    assert [g.index for g in gs] == [0, 1, 2]
    gs = guidance_for_targets(p, t, targets, BHA_DLS, passed=[1])
    assert [g.remaining for g in gs] == [False, False, True]
    gs = guidance_for_targets(p, t, targets, BHA_DLS, passed=[False, False, True])
    assert [g.remaining for g in gs] == [False, True, False]
    g = guidance_for_targets(p, t, targets, BHA_DLS)[1]
    d = np.array(targets[1]) - p
    assert g.distance_3d_m == pytest.approx(float(np.linalg.norm(d)))
    assert g.distance_across_m == pytest.approx(math.hypot(0.05, 0.04))
    assert g.along_hole_m == pytest.approx(0.1)
    assert g.azimuth_to_target_rad == pytest.approx(math.atan2(0.04, 0.05))
    assert g.inclination_to_target_rad == pytest.approx(math.atan2(math.hypot(0.05, 0.04), 0.1))
    assert g.tool_face_magnetic_rad == pytest.approx(math.atan2(0.04, 0.05))
    assert math.isnan(g.tool_face_gravity_rad)  # vertical hole
    assert g.dls_required_rad_m == pytest.approx(2 * g.distance_across_m / g.distance_3d_m**2)


def test_mode_threshold_is_a_parameter():
    t = tangent_from_inclination_azimuth(math.radians(8), 0.0)
    target = [(0.1, 0.05, 0.5)]
    (g,) = guidance_for_targets(np.zeros(3), t, target, BHA_DLS)
    assert g.tool_face_mode == "gravity"
    assert g.tool_face_rad == g.tool_face_gravity_rad
    (g,) = guidance_for_targets(
        np.zeros(3), t, target, BHA_DLS, magnetic_below_inc_rad=math.radians(10)
    )
    assert g.tool_face_mode == "magnetic"
    assert g.tool_face_rad == g.tool_face_magnetic_rad


# ----------------------------------------------------------------------------- uncertainty
def test_guidance_std_matches_monte_carlo_and_the_closed_form_dls_gradient():
    from sim_core.guidance import guidance_std

    rng = np.random.default_rng(3)
    p = np.array([0.02, 0.01, 0.3])
    t = np.array([0.15, 0.05, 0.98])
    t /= np.linalg.norm(t)
    target = np.array([0.07, 0.0, 0.5])
    g = guidance_for_targets(p, t, [target], 0.75)[0]
    a = rng.normal(size=(6, 6))
    cov = a @ a.T * 1e-7
    s_dls, s_tf = guidance_std(g, p, t, cov)
    # closed form: ∂DLS/∂p = (−2n + 4a·d/D²)/D², ∂DLS/∂t = −2(d·t)·n/D² (δt ⟂ t)
    d = target - p
    dist = np.linalg.norm(d)
    along = d @ t
    perp = d - along * t
    across = np.linalg.norm(perp)
    n = perp / across
    g_p = (-2.0 * n + 4.0 * across * d / dist**2) / dist**2
    g_t = -2.0 * along * n / dist**2
    proj = np.eye(3) - np.outer(t, t)  # a unit tangent only moves across itself
    jac = np.concatenate([g_p, proj @ g_t])
    pt = np.zeros((6, 6))
    pt[0:3, 0:3] = np.eye(3)
    pt[3:6, 3:6] = proj
    want = float(np.sqrt(jac @ (pt @ cov @ pt.T) @ jac))
    assert s_dls == pytest.approx(want, rel=0.05)
    samples = rng.multivariate_normal(np.concatenate([p, t]), cov, size=4000)
    dls, tf = [], []
    for x in samples:
        gx = guidance_for_targets(x[0:3], x[3:6], [target], 0.75)[0]
        dls.append(gx.dls_required_rad_m)
        tf.append(math.remainder(gx.tool_face_rad - g.tool_face_rad, 2 * math.pi))
    assert np.std(dls) == pytest.approx(s_dls, rel=0.1)
    assert np.std(tf) == pytest.approx(s_tf, rel=0.1)


def test_reached_target_has_no_steering_numbers():
    """The bit at a target's depth, 0.1 mm from it: its distance, not an arc back up to it."""
    from sim_core.guidance import guidance_for_targets

    p = np.array([0.0, 0.0, 0.20005])
    t = np.array([0.0, 0.0, 1.0])
    targets = [[0.00006, 0.0, 0.2], [0.07, 0.0, 0.5]]
    at, ahead = guidance_for_targets(p, t, targets, bha_dls_rad_m=0.7575)
    assert not at.remaining and ahead.remaining
    d = at.as_dict()
    for key in (
        "dls_required_deg_m",
        "reachable",
        "azimuth_to_target_deg",
        "inclination_to_target_deg",
        "tool_face_deg",
    ):
        assert d[key] is None, key
    assert d["distance_3d_m"] < 1e-3
    a = ahead.as_dict()
    assert a["dls_required_deg_m"] is not None and 0.0 <= a["inclination_to_target_deg"] < 90.0


def test_the_fast_constructions_are_those_of_the_dataclass():
    """`TargetGuidance.of` is `TargetGuidance(**values)` and `with_std` is `replace`: equal, of
    the same fields (in the same order), hashing alike."""
    targets = np.array([[0.3, 0.1, 1.0], [0.0, 0.0, 0.2], [-0.2, 0.4, 2.0]])
    made = guidance_for_targets(np.array([0.01, 0.0, 0.5]), np.array([0.1, 0.0, 1.0]), targets, 0.3)
    names = [f.name for f in dataclasses.fields(TargetGuidance)]
    for g in made:
        assert list(vars(g)) == names
        init = TargetGuidance(**{n: getattr(g, n) for n in names[:-2]})
        assert g == init and hash(g) == hash(init)
        std = g.with_std(0.25, 0.5)
        assert std == dataclasses.replace(g, dls_required_std_rad_m=0.25, tool_face_std_rad=0.5)
        assert list(vars(std)) == names and g.dls_required_std_rad_m != 0.25  # g kept as it was


def _jacobian_by_arrays(phi, theta, psi, alpha):
    """`bit_direction_jacobian` as numpy arrays (the form before it went over floats)."""
    h = 1e-6
    x = np.array([phi, theta, psi], dtype=float)
    jac = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        jac[:, j] = (bit_direction_i(*(x + e), alpha) - bit_direction_i(*(x - e), alpha)) / (
            2.0 * h
        )
    return jac


_ANGLE = st.one_of(
    st.floats(-7.0, 7.0, allow_nan=False), st.sampled_from([0.0, -0.0, 1e-300, -1e-300])
)


@settings(max_examples=300, deadline=None)
@given(_ANGLE, _ANGLE, _ANGLE, st.floats(0.0, 0.1))
def test_the_bit_direction_jacobian_over_floats_is_the_arrays_bit_for_bit(phi, theta, psi, a):
    jac = bit_direction_jacobian(phi, theta, psi, a)
    assert jac.tobytes() == _jacobian_by_arrays(phi, theta, psi, a).tobytes()
