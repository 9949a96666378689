"""Drill-pipe bending in planning: course curvature of a path and the minimum-radius warnings.

That a scenario's warnings reach the run's summary is tested with s3-twist-off
(tests/sim_core/test_supervisor.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim_core.config import DrillStringConfig
from sim_core.planning import ReferencePath
from sim_core.planning.bending import (
    bending_warnings,
    max_course_curvature,
    with_bending_warnings,
)

LIMITS = DrillStringConfig().limits()  # 6061-T6, minimum 1.32 m (elastic 1.19 m)
COURSE = 0.025


def _arc(radius_m: float, angle_rad: float = 0.5, n: int = 501) -> ReferencePath:
    """A vertical-start arc in the x–z plane of {I}, from (0, 0, 0.1)."""
    a = np.linspace(0.0, angle_rad, n)
    pts = np.stack([radius_m * (1 - np.cos(a)), 0 * a, 0.1 + radius_m * np.sin(a)], axis=1)
    return ReferencePath.from_points(pts, "test")


@pytest.mark.parametrize("radius", [0.5, 1.32, 4.0])
def test_course_curvature_of_an_arc_is_one_over_its_radius(radius):
    kappa, _ = max_course_curvature(_arc(radius), COURSE)
    assert kappa == pytest.approx(1.0 / radius, rel=1e-3)


def test_a_kink_counts_over_the_course_not_one_sample():
    pts = np.array([[0, 0, 0.1 + 1e-3 * k] for k in range(200)], dtype=float)
    bend = math.radians(6.0)
    tail = pts[-1] + np.outer(np.arange(1, 200) * 1e-3, [math.sin(bend), 0.0, math.cos(bend)])
    path = ReferencePath.from_points(np.vstack([pts, tail]), "test")
    kappa, s = max_course_curvature(path, COURSE)
    assert path.max_curvature_rad_m() > 50.0  # the dense samples see a spike
    assert kappa == pytest.approx(bend / COURSE, rel=0.05)
    assert 0.199 - COURSE <= s <= 0.199


def test_path_tighter_than_the_minimum_radius_is_warned():
    tight = bending_warnings(_arc(1.0), LIMITS, 0.5, COURSE)
    assert len(tight) == 1
    assert tight[0].startswith("reference path bends to a radius of 1.00 m")
    assert (
        "below the drill pipe's minimum 1.32 m (6061-T6 aluminium; elastic limit 1.19 m)"
        in (tight[0])
    )
    assert bending_warnings(_arc(1.5), LIMITS, 0.5, COURSE) == []


def test_bha_building_tighter_than_the_minimum_radius_is_warned():
    # thesis: 5.1° over L1 + L2 = 0.235 m builds 43.4 °/m, a radius of 1.32 m (just inside)
    dls_51 = 2 * math.radians(5.1) / 0.235
    assert bending_warnings(_arc(2.0), LIMITS, dls_51, COURSE) == []
    dls_6 = 2 * math.radians(6.0) / 0.235
    w = bending_warnings(_arc(2.0), LIMITS, dls_6, COURSE)
    assert w == [
        f"BHA DLS {math.degrees(dls_6):.1f} °/m drills a radius of {1 / dls_6:.2f} m, below the "
        "drill pipe's minimum 1.32 m (6061-T6 aluminium; elastic limit 1.19 m)"
    ]


def test_with_bending_warnings_keeps_the_path_and_its_own_warnings():
    base = _arc(1.0)
    base = ReferencePath(base.points_i, base.s_m, "test", ("collinear targets",), {"k": 1})
    out = with_bending_warnings(base, LIMITS, 0.5, COURSE)
    assert out.warnings[0] == "collinear targets" and len(out.warnings) == 2
    np.testing.assert_array_equal(out.points_i, base.points_i)
    assert out.info == {"k": 1}
    straight = _arc(100.0)
    assert with_bending_warnings(straight, LIMITS, 0.5, COURSE) is straight
