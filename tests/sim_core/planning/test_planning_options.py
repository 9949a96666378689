"""Option grid, the scenario of an option, the run key and the ranking."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim_core.config import load_scenario
from sim_core.planning.options import (
    Option,
    option_grid,
    option_scenario,
    option_stats,
    rank_options,
    run_key,
)

SCEN = Path(__file__).resolve().parents[3] / "scenarios"


def test_grid_is_every_combination_in_a_fixed_order():
    g = option_grid([6, 5.1, 6], ["nmpc", "spline"], ["pid"])
    assert [o.key for o in g] == [
        "5.1deg-nmpc-pid",
        "5.1deg-spline-pid",
        "6deg-nmpc-pid",
        "6deg-spline-pid",
    ]


def test_option_scenario_sets_bha_path_controller_and_noise():
    base = load_scenario(SCEN / "s3-competition.yaml")
    sc = option_scenario(base, Option(7.0, "circle", "mpc"), "realistic")
    assert sc.bha.bent_angle_deg == 7.0 and 7.0 in sc.bha.bent_angles_available_deg
    assert sc.path.method == "circle" and not sc.path.set_bent_angle_from_circle
    assert sc.controller.kind == "mpc"
    assert sc.noise.acc_bias == 0.05 and sc.noise.w_pos == 1e-8
    quiet = option_scenario(sc, Option(7.0, "circle", "mpc"), "none")
    assert quiet.noise.acc_bias == 0.0 and quiet.noise.w_omega == 0.0
    assert sc.targets == base.targets


def test_a_thesis_scenario_file_and_its_option_have_the_same_run_key():
    base = load_scenario(SCEN / "s3-competition-noisy.yaml")
    thesis = load_scenario(SCEN / "s3-noisy-pid-nmpc.yaml")
    sc = option_scenario(base, Option(5.1, "nmpc", "pid"), "realistic")
    assert run_key(sc, 3) == run_key(thesis, 3)
    assert run_key(sc, 3) != run_key(sc, 4)
    other = option_scenario(base, Option(5.1, "nmpc", "mpc"), "realistic")
    assert run_key(other, 3) != run_key(sc, 3)


def _rec(seed, score, finished=True, errs=(0.001, 0.01, 0.03)):
    return {
        "seed": seed,
        "score_m": score,
        "target_errors_m": list(errs),
        "finished": finished,
        "sim_time_s": 800.0 + seed,
        "fallbacks": 1,
        "safety_sequences": 0,
    }


def test_stats_median_p90_worst_and_tolerance_share():
    recs = [_rec(s, 0.01 * s, errs=(0.001, 0.01 * s, 0.0)) for s in range(1, 11)]
    st = option_stats(recs, 3, [0.02, 0.05, 0.02])
    assert st["median_m"] == pytest.approx(0.055)
    assert st["p90_m"] == pytest.approx(0.091)
    assert st["worst_m"] == pytest.approx(0.10)
    assert st["target_within_tolerance"] == [1.0, 0.5, 1.0]
    assert st["fallbacks"] == 10 and st["unfinished"] == 0
    assert st["time_to_finish_s"] == pytest.approx(805.5)


def test_unfinished_runs_count_as_infinite_misses():
    recs = [_rec(1, 0.01), _rec(2, 0.001, finished=False), _rec(3, 0.02)]
    st = option_stats(recs, 3, [0.02] * 3)
    assert st["median_m"] == pytest.approx(0.02)
    assert st["worst_m"] is None  # infinite
    assert st["unfinished"] == 1


def test_ranking_best_first_ties_broken_by_p90_then_option_and_only_given_seeds():
    a, b, c = (
        Option(5.1, "spline", "pid"),
        Option(6.0, "spline", "pid"),
        Option(4.0, "spline", "pid"),
    )
    recs = {
        a: [_rec(1, 0.03), _rec(2, 0.03), _rec(3, 0.001)],
        b: [_rec(1, 0.03), _rec(2, 0.03), _rec(3, 0.5)],
        c: [_rec(1, 0.02), _rec(2, 0.04), _rec(3, 0.9)],
    }
    on12 = [o for o, _ in rank_options(recs, 3, [0.02] * 3, seeds=[1, 2])]
    assert on12 == [a, b, c]  # a, b equal on 1–2 (tie → option order); c's median 0.03 too
    on123 = [o for o, _ in rank_options(recs, 3, [0.02] * 3)]
    assert on123[0] == a
