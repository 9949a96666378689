"""Golden runs: a refactor leaves the scores, the transitions and the Frames' fingerprint equal.

The goldens were recorded by `python -m tests.golden.record` before the code they guard moved.
Scores and sums agree to 1e-9 (relative for the sums over ~8,000 ticks); transitions exactly in
order, mode and reason, their times to 1e-9 s.
"""

from __future__ import annotations

import json
import math

import pytest

from tests.golden.record import GOLDEN_RUNS, HERE, SUMMARY_KEYS, golden_run

TOL = 1e-9


def _close(a, b) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) or isinstance(b, float):
        if a is None or b is None:
            return a is b
        return math.isclose(a, b, rel_tol=TOL, abs_tol=TOL)
    return a == b


@pytest.mark.parametrize(("name", "seed"), GOLDEN_RUNS)
def test_golden_run_is_unchanged(name, seed):
    want = json.loads((HERE / f"{name}-seed{seed}.json").read_text())
    got = golden_run(name, seed)
    for key in SUMMARY_KEYS:
        assert _close(got[key], want[key]), f"{key}: {got[key]} != {want[key]}"
    assert got["survey_stations"] == want["survey_stations"]
    assert len(got["transitions"]) == len(want["transitions"])
    for g, w in zip(got["transitions"], want["transitions"], strict=True):
        assert (g["from"], g["to"], g["reason"]) == (w["from"], w["to"], w["reason"])
        assert math.isclose(g["t"], w["t"], abs_tol=TOL)
    for key, w in want["fingerprint"].items():
        assert _close(got["fingerprint"][key], w), (
            f"fingerprint {key}: {got['fingerprint'][key]} != {w}"
        )
