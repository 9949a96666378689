"""Drill-string mechanics against the thesis's numbers (§3.3–3.4, Table 3.3).

Tolerance 2 %: the thesis rounds to three figures (0.5 % at 1.19 m, 0.8 % at 6.0 N·m) and does
not state its material constants; handbook E and σ_ys differ by < 1 % between sources
(e.g. 68.9 vs 69 GPa for 6061-T6). Anything within 2 % is the same computation.
"""

from __future__ import annotations

import math
import re

import pytest

from sim_core.config import DrillStringConfig, ScenarioError, drillstring_limits, scenario_from_dict
from sim_core.mechanics import (
    AL_6061_T6,
    DRILL_PIPE,
    SS_316,
    DrillStringLimits,
    bending_stress,
    burst_pressure,
    critical_slenderness,
    displacement_for_radius,
    euler_stress,
    johnson_stress,
    max_wob_buckling,
    min_radius_of_curvature,
    radius_for_displacement,
    twist_off_torque,
)
from sim_core.units import BAR_PA as BAR
from sim_core.units import INCH_M as INCH

REL = 0.02


def test_pipe_geometry():
    assert DRILL_PIPE.id_m == pytest.approx(0.277 * INCH)
    assert DRILL_PIPE.area_m2 == pytest.approx(3.2377e-5, rel=1e-4)
    assert DRILL_PIPE.second_moment_m4 == pytest.approx(2.8378e-10, rel=1e-4)


def test_min_radius_of_curvature_aluminium_reproduces_thesis():
    assert min_radius_of_curvature(AL_6061_T6) == pytest.approx(1.19, rel=REL)


def test_min_radius_of_curvature_steel_does_not_reproduce_thesis():
    # Thesis: 4.86 m. Handbook 316 (E 193 GPa, σ_ys 205 MPa) gives E·r/σ_ys = 4.48 m, 8 % short;
    # 4.86 m would need σ_ys/E = 9.80e-4 (e.g. 189 MPa at 193 GPa). Asserting our figure.
    rc = min_radius_of_curvature(SS_316)
    assert rc == pytest.approx(4.484, rel=1e-3)
    assert abs(rc / 4.86 - 1.0) > REL


def test_displacement_radius_pairs_of_the_thesis():
    # §3.4.3: 4.86 m ↔ 1.05 in, 1.19 m ↔ 4.48 in, 1.32 m ↔ 4 in
    for rc, h_in in ((4.86, 1.05), (1.19, 4.48), (1.32, 4.0)):
        assert displacement_for_radius(rc) / INCH == pytest.approx(h_in, rel=REL)
        assert radius_for_displacement(h_in * INCH) == pytest.approx(rc, rel=REL)
    # §3.4.4: 22.6° over 52.1 cm, 43.4 °/m at RC = 1.32 m
    rc = radius_for_displacement(4.0 * INCH)
    dogleg = math.asin(20 * INCH / rc)
    assert math.degrees(dogleg) == pytest.approx(22.6, rel=REL)
    assert rc * dogleg == pytest.approx(0.521, rel=REL)
    assert DrillStringLimits().max_dls_deg_m == pytest.approx(43.4, rel=REL)


@pytest.mark.parametrize("h_in, limit_nm", [(0.0, 21.3), (2.375, 17.0), (3.19, 13.2), (4.0, 6.0)])
def test_twist_off_limits_table_3_3(h_in, limit_nm):
    lim = DrillStringLimits()
    assert lim.twist_off_torque_nm(h_in * INCH) == pytest.approx(limit_nm, rel=REL)


@pytest.mark.parametrize(
    "p_bar, h_in, lo, hi",
    [
        (10, 0.0, 21.3, 21.4),
        (10, 2.375, 17.0, 17.9),
        (10, 3.19, 13.3, 14.7),
        (10, 4.0, 6.2, 9.3),
        (100, 0.0, 21.3, 21.3),
        (100, 2.375, 17.0, 17.8),
        (100, 3.19, 13.2, 14.6),
        (100, 4.0, 6.0, 9.1),
    ],
)
def test_twist_off_ranges_table_3_3(p_bar, h_in, lo, hi):
    # ranges over WOB 0 … 500 N (the text does not list Figure 3.9's WOBs; this range fits)
    rc = radius_for_displacement(h_in * INCH)
    t_hi = twist_off_torque(AL_6061_T6, DRILL_PIPE, rc, p_bar * BAR, 0.0)
    t_lo = twist_off_torque(AL_6061_T6, DRILL_PIPE, rc, p_bar * BAR, 500.0)
    assert t_hi == pytest.approx(hi, rel=REL)
    assert t_lo == pytest.approx(lo, rel=REL)


def test_twist_off_unbent_is_von_mises_pure_shear():
    t = twist_off_torque(AL_6061_T6, DRILL_PIPE, math.inf, 0.0, 0.0)
    geo = (
        math.pi
        / 16
        * (DRILL_PIPE.od_m**2 - DRILL_PIPE.id_m**2)
        * (DRILL_PIPE.od_m + DRILL_PIPE.id_m)
    )
    assert t == pytest.approx(AL_6061_T6.yield_pa / math.sqrt(3) * geo, rel=1e-12)
    # yielded by bending alone: no torque left
    rc_yield = min_radius_of_curvature(AL_6061_T6)
    assert twist_off_torque(AL_6061_T6, DRILL_PIPE, rc_yield * 0.5, 0.0, 0.0) == 0.0


def test_bending_stress_reaches_yield_at_min_radius():
    rc = min_radius_of_curvature(AL_6061_T6)
    assert bending_stress(AL_6061_T6, rc, DRILL_PIPE.od_m / 2) == pytest.approx(276e6)
    assert bending_stress(AL_6061_T6, math.inf, DRILL_PIPE.od_m / 2) == 0.0


def test_buckling_euler_johnson():
    k = 1.0
    rs_cr = critical_slenderness(AL_6061_T6, k)
    assert rs_cr == pytest.approx(math.sqrt(2 * math.pi**2 * 68.9e9 / 276e6))
    l_cr = rs_cr * DRILL_PIPE.radius_of_gyration_m
    # Euler and Johnson meet at the critical slenderness, at σ_ys/2
    assert euler_stress(AL_6061_T6, DRILL_PIPE, l_cr, k) == pytest.approx(138e6, rel=1e-9)
    assert johnson_stress(AL_6061_T6, DRILL_PIPE, l_cr, k) == pytest.approx(138e6, rel=1e-9)
    # long column: Euler load π²EI/(KL)²
    f = max_wob_buckling(AL_6061_T6, DRILL_PIPE, 1.0, k)
    assert f == pytest.approx(math.pi**2 * 68.9e9 * DRILL_PIPE.second_moment_m4, rel=1e-9)
    # short column: Johnson, below yield
    f_short = max_wob_buckling(AL_6061_T6, DRILL_PIPE, 0.5 * l_cr, k)
    assert DRILL_PIPE.area_m2 * 138e6 < f_short < DRILL_PIPE.area_m2 * 276e6
    assert DrillStringLimits().max_wob_n == pytest.approx(f)


def test_burst():
    p3 = burst_pressure(AL_6061_T6, DRILL_PIPE, 3.0)
    assert p3 == pytest.approx(2 * 0.875 * 276e6 * 0.049 / 0.375 / 3)
    assert p3 / BAR == pytest.approx(210.4, rel=1e-3)
    lim = DrillStringLimits()
    assert lim.burst_tripping_pa == pytest.approx(1.5 * lim.burst_drilling_pa)
    assert lim.burst_drilling_pa > 100 * BAR  # the thesis's 100 bar is safe


def test_limits_dls_and_twist_off_consistent():
    lim = DrillStringLimits()
    assert lim.max_dls_rad_m == pytest.approx(1 / 1.32)
    assert lim.min_radius_elastic_m < lim.min_radius_safe_m
    assert lim.twist_off_torque_at_dls_nm(0.0) == pytest.approx(lim.twist_off_torque_nm(0.0))
    rc = radius_for_displacement(4 * INCH)
    assert lim.twist_off_torque_at_dls_nm(1 / rc) == pytest.approx(
        lim.twist_off_torque_nm(4 * INCH)
    )


# ----------------------------------------------------------------------------- typed limits
def test_scenario_default_pipe_is_spec_11():
    cfg = DrillStringConfig()
    lim = cfg.limits()  # the thesis's 20 in build
    assert lim.material is AL_6061_T6
    assert lim.pipe.od_m == pytest.approx(0.375 * INCH)
    assert lim.pipe.wall_m == pytest.approx(0.049 * INCH)
    assert lim.min_radius_safe_m == 1.32
    assert lim.min_radius_elastic_m == pytest.approx(1.19, rel=REL)
    for h_in, limit_nm in ((0.0, 21.3), (2.375, 17.0), (3.19, 13.2), (4.0, 6.0)):
        assert lim.twist_off_torque_nm(h_in * INCH) == pytest.approx(limit_nm, rel=REL)
    assert lim.max_wob_n == pytest.approx(max_wob_buckling(AL_6061_T6, DRILL_PIPE, 1.0, 1.0))


def test_safety_factors_divide_the_limits():
    base = DrillStringConfig().limits()
    sf = DrillStringConfig(buckling_safety_factor=2.0, twist_off_safety_factor=1.5).limits()
    assert sf.max_wob_n == pytest.approx(base.max_wob_n / 2.0)
    assert sf.buckling_load_n == pytest.approx(base.buckling_load_n)
    assert sf.twist_off_torque_nm(4 * INCH) == pytest.approx(
        base.twist_off_torque_nm(4 * INCH) / 1.5
    )


def test_scenario_build_runs_from_the_pilot_to_the_last_target():
    sc = scenario_from_dict({"targets": [[0.0, 0.0, 0.2], [0.07, 0.0, 0.5], [0.2, 0.05, 0.8]]})
    lim = drillstring_limits(sc)
    assert lim.build_tvd_m == pytest.approx(0.8 - 4 * INCH)
    # a longer build bends less for the same displacement: a higher limit than Table 3.3's
    assert lim.twist_off_torque_nm(4 * INCH) > 6.0 * (1 + REL)
    fixed = scenario_from_dict(
        {"targets": [[0.0, 0.0, 0.2]], "drillstring": {"build_tvd_m": 20 * INCH}}
    )
    assert drillstring_limits(fixed).twist_off_torque_nm(4 * INCH) == pytest.approx(6.0, rel=REL)


def test_twist_off_check_names_the_limit_and_its_value():
    lim = DrillStringConfig().limits()
    c = lim.twist_off_check(-7.9, 4 * INCH)  # either direction of rotation
    assert c.exceeded and c.code == "twist_off"
    assert c.value == pytest.approx(7.9) and c.limit == pytest.approx(6.0, rel=REL)
    msg = c.message()
    assert msg.startswith("TD torque 7.90 N·m above twist-off limit 6.0")
    assert "at 4.0 in (0.102 m) displacement" in msg
    ok = lim.twist_off_check(0.21, 4 * INCH)
    assert not ok.exceeded and ok.ratio == pytest.approx(0.21 / c.limit)
    assert "TD torque 0.21 N·m at 3% of twist-off limit 6.05 N·m" in ok.message()


def test_buckling_check_names_the_limit_and_its_value():
    lim = DrillStringConfig(free_length_m=2.0).limits()
    want = math.pi**2 * AL_6061_T6.e_pa * DRILL_PIPE.second_moment_m4 / 2.0**2
    c = lim.buckling_check(60.0)
    assert c.limit == pytest.approx(want) and c.exceeded
    assert c.message().startswith(f"WOB 60 N above buckling limit {want:.0f} N")
    assert not lim.buckling_check(30.0).exceeded


def test_steel_pipe_yields_in_bending_beyond_about_an_inch_of_build():
    # §3.4.3: 316 steel stays elastic only to RC 4.86 m (here 4.48 m, see above): beyond that
    # bending alone reaches yield and no torque is left
    lim = DrillStringConfig(material="316", min_radius_m=4.86).limits()
    h_yield = displacement_for_radius(lim.min_radius_elastic_m)
    assert lim.twist_off_torque_nm(1.2 * h_yield) == 0.0
    c = lim.twist_off_check(0.21, 1.2 * h_yield)
    assert c.exceeded and "bending alone yields the pipe" in c.message()


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("od_m", 0.5, "drillstring.od_m"),
        ("wall_m", 0.0, "drillstring.wall_m"),
        ("free_length_m", -1.0, "drillstring.free_length_m"),
        ("k_factor", 3.0, "drillstring.k_factor"),
        ("buckling_safety_factor", 0.5, "drillstring.buckling_safety_factor"),
        ("alarm_fraction", 1.5, "drillstring.alarm_fraction"),
        ("material", "titanium", "drillstring.material"),
        ("wall_m", 0.005, "wall_m 0.005 m must be less than half od_m"),
        ("min_radius_m", 1.0, "min_radius_m 1 m is below the elastic limit 1.19 m"),
    ],
)
def test_bad_drillstring_fields_are_named(field, value, words):
    with pytest.raises(ScenarioError, match=re.escape(words)):
        scenario_from_dict({"targets": [[0.0, 0.0, 0.2]], "drillstring": {field: value}})


def test_steel_needs_its_own_minimum_radius():
    with pytest.raises(ScenarioError, match="elastic limit 4.48 m of this 316 pipe"):
        scenario_from_dict({"targets": [[0.0, 0.0, 0.2]], "drillstring": {"material": "316"}})


@pytest.mark.parametrize(
    ("wob", "torque", "h_in", "code"),
    [
        (30.0, 0.2, 0.0, None),
        (200.0, 0.2, 0.0, "buckling"),
        (30.0, -7.0, 4.0, "twist_off"),
        (30.0, 7.0, 0.0, None),
        (200.0, 7.0, 4.0, "buckling"),
    ],
)
def test_exceeded_agrees_with_the_checks(wob, torque, h_in, code):
    lim = DrillStringConfig().limits()
    got = lim.exceeded(wob, torque, h_in * INCH)
    assert (got and got.code) == code
    first = next((c for c in lim.checks(wob, torque, h_in * INCH) if c.exceeded), None)
    assert got == first
