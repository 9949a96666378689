"""ReferencePath: interpolation, tangent, curvature and windowed projection."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_core.planning import ReferencePath


def _line():
    pts = np.linspace([0.0, 0.0, 0.0], [0.3, 0.0, 0.4], 11)
    return ReferencePath.from_points(pts, "line")


def _circle(radius=0.5, n=721, turns=1.0):
    th = np.linspace(0.0, 2 * math.pi * turns, n)
    pts = np.stack([radius * np.cos(th), radius * np.sin(th), np.zeros_like(th)], axis=1)
    return ReferencePath.from_points(pts, "ring")


def test_from_points_arc_length_and_duplicates():
    p = ReferencePath.from_points(np.array([[0, 0, 0], [0, 0, 0], [0, 0, 1.0], [0, 1.0, 1.0]]), "x")
    assert len(p.points_i) == 3
    np.testing.assert_allclose(p.s_m, [0.0, 1.0, 2.0])
    assert p.length_m == 2.0
    with pytest.raises(ValueError):
        ReferencePath.from_points(np.zeros((3, 3)), "x")
    with pytest.raises(ValueError):
        p.points_i[0, 0] = 1.0  # read-only


def test_point_tangent_on_line():
    path = _line()
    assert path.length_m == pytest.approx(0.5)
    np.testing.assert_allclose(path.point_at(0.25), [0.15, 0.0, 0.2])
    np.testing.assert_allclose(path.point_at(-1.0), [0, 0, 0])
    np.testing.assert_allclose(path.point_at(9.0), [0.3, 0, 0.4])
    np.testing.assert_allclose(path.tangent_at(0.1), [0.6, 0.0, 0.8])
    assert path.max_curvature_rad_m() == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.2, 0.7), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_project_on_line(s, dy, dn):
    path = _line()
    t = np.array([0.6, 0.0, 0.8])
    n = np.array([0.8, 0.0, -0.6])
    p = s * t + dy * np.array([0.0, 1.0, 0.0]) + dn * n
    assert path.project(p) == pytest.approx(min(max(s, 0.0), 0.5), abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.01, 2 * math.pi - 0.01), st.floats(0.3, 0.8))
def test_project_on_circle(theta, r):
    path = _circle(radius=0.5)
    p = np.array([r * math.cos(theta), r * math.sin(theta), 0.05])
    seg = float(np.max(np.diff(path.s_m)))
    assert path.project(p) == pytest.approx(0.5 * theta, abs=0.5 * seg)


def test_curvature_of_circle_samples():
    path = _circle(radius=0.5, turns=0.5)
    assert path.curvature_at(0.3) == pytest.approx(2.0, rel=1e-4)
    assert path.max_curvature_rad_m() == pytest.approx(2.0, rel=1e-4)


def test_project_window_stays_on_branch():
    # a full ring: the point near the start is also near the end; the hint decides
    path = _circle(radius=0.5, turns=1.0)
    p = np.array([0.5, -0.001, 0.0])  # just "before" angle 0, i.e. near s = L
    assert path.project(p) == pytest.approx(path.length_m, abs=0.01)
    assert path.project(p, s_hint=0.0, window_m=0.05) == pytest.approx(0.0, abs=1e-3)
    # the window is respected forward too
    far = path.point_at(1.0)
    assert path.project(far, s_hint=0.2, window_m=0.1) == pytest.approx(0.3, abs=1e-12)
    # and backward only by the small margin
    assert path.project(path.point_at(0.1), s_hint=0.5, window_m=0.1) >= 0.5 - 1e-3 - 1e-12


def test_points_at_is_point_at_for_each_arc_length():
    """The vectorised lookup gives point_at's numbers exactly (clamped ends and vertices too)."""
    p = _circle(n=97)
    rng = np.random.default_rng(1)
    s = np.concatenate([rng.uniform(-0.2, p.length_m + 0.2, 500), p.s_m, [0.0, p.length_m]])
    assert np.array_equal(p.points_at(s), np.array([p.point_at(x) for x in s]))


def test_queries_on_the_paths_constants_are_the_numbers_worked_out_afresh():
    """point_at, tangent_at and the arc-length search read the path's per-run constants
    (segments, lengths, tangents once worked out): the same numbers as from the points."""
    path = _circle(radius=0.3, n=301)
    p, s = path.points_i, path.s_m
    for q in np.linspace(-0.1, path.length_m + 0.1, 97):
        i = min(max(int(np.searchsorted(s, q, side="right")) - 1, 0), len(s) - 2)
        sc = min(max(q, 0.0), path.length_m)
        w = (sc - s[i]) / (s[i + 1] - s[i])
        assert np.array_equal(path.point_at(q), p[i] + w * (p[i + 1] - p[i]))
        d = p[i + 1] - p[i]
        t = path.tangent_at(q)
        assert np.array_equal(t, d / np.linalg.norm(d))
        assert not t.flags.writeable  # one array per segment: shared, so read-only


def _project_every_segment_clipped(path, p, s_hint, window_m, back_m):
    """The windowed projection as first written: every segment's t clipped to its part of
    [s_hint − back_m, s_hint + window_m] (the reference the cheaper search is held to; the
    window [L, L] is the last segment's end)."""
    lo = min(max(s_hint - back_m, 0.0), path.length_m)
    hi = min(max(s_hint + window_m, lo), path.length_m)
    s, pts = path.s_m, path.points_i
    i0 = min(max(int(np.searchsorted(s, lo, side="right")) - 1, 0), len(s) - 2)
    i1 = max(min(int(np.searchsorted(s, hi, side="left")), len(s) - 1), i0 + 1)
    a, d = pts[i0:i1], pts[i0 + 1 : i1 + 1] - pts[i0:i1]
    s0, seg_len = s[i0:i1], s[i0 + 1 : i1 + 1] - s[i0:i1]
    t = np.einsum("ij,ij->i", p - a, d) / seg_len**2
    t_lo = np.minimum(np.maximum((lo - s0) / seg_len, 0.0), 1.0)
    t_hi = np.minimum(np.maximum((hi - s0) / seg_len, 0.0), 1.0)
    t = np.minimum(np.maximum(t, t_lo), t_hi)
    r = p - (a + t[:, None] * d)
    k = int(np.argmin(np.einsum("ij,ij->i", r, r)))
    return float(s0[k] + t[k] * seg_len[k])


def test_windowed_project_is_every_segment_clipped_to_the_window():
    """Only the window's end segments are clipped to it (the ones between lie inside): the
    same arc length, bit for bit, as clipping every segment — near and far from the path, on
    a ring that passes near itself, hints at the ends, windows shorter than a segment."""
    rng = np.random.default_rng(7)
    for path in (_circle(radius=0.5, n=361), _circle(radius=0.2, n=50, turns=1.5), _line()):
        L = path.length_m
        for _ in range(400):
            hint = float(rng.choice([0.0, L, rng.uniform(-0.05, L + 0.05)]))
            window = float(rng.choice([0.05, 1e-4, rng.uniform(0.0, 0.3)]))
            back = float(rng.choice([1e-3, 0.0, rng.uniform(0.0, 0.05)]))
            off = rng.normal(scale=rng.choice([1e-4, 0.05]), size=3)
            p = path.point_at(rng.uniform(0.0, L)) + off
            got = path.project(p, s_hint=hint, window_m=window, back_m=back)
            assert got == _project_every_segment_clipped(path, p, hint, window, back)
