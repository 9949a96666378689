"""Golden runs: a refactor leaves the scores, the transitions and the Frames' fingerprint equal.

The goldens were recorded by `python -m tests.golden.record` before the code they guard moved.
Scores and sums agree to 1e-9 (relative for the sums over ~8,000 ticks); transitions exactly in
order, mode and reason, their times to 1e-9 s. The goldens are the NMPC's pure path; its compiled
path (numba) computes the same QPs to rounding (~1e-14), which a closed loop with an active-set
QP and a line search eventually turns into a different decision (a tick where a step is
accepted or a constraint enters), so its run is held to the golden within `COMPILED_TOL_M`.

The PID runs are the same to ~1e-11 whatever CPU runs them. The NMPC's pure path is not: its
QP data go through numpy's matrix products, and OpenBLAS picks their kernel by CPU, so another
x86 CPU rounds them differently and the closed loop carries that on. Measured on one machine
with each kernel forced (`OPENBLAS_CORETYPE`): Haswell, Zen, Sandybridge and Prescott differ
from the golden (recorded on another machine) by at most 5.7e-7 relative (a sum of true
positions; the scores by 5e-9 m), with the same transitions at the same times. That run's
numbers are held to `CROSS_CPU_REL` instead of `TOL`; its transitions stay exact.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.golden.record import GOLDEN_RUNS, HERE, SUMMARY_KEYS, golden_run

TOL = 1e-9
# the compiled NMPC path against the pure path's golden: scores and per-target misses, m (a
# tenth of the seed-to-seed spread of S3; measured: 1.9e-5 m on seed 1, 4.9e-6 m on seed 2)
COMPILED_TOL_M = 5e-4
# the NMPC's pure path on another CPU's BLAS kernel (measured worst 5.7e-7, see above)
CROSS_CPU_REL = 1e-5
CPU_DEPENDENT = {"s3-noisy-nmpc-spline"}


def _close(a, b, rel: float = TOL) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y, rel) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) or isinstance(b, float):
        if a is None or b is None:
            return a is b
        return math.isclose(a, b, rel_tol=rel, abs_tol=TOL)
    return a == b


@pytest.mark.parametrize(("name", "seed"), GOLDEN_RUNS)
def test_golden_run_is_unchanged(name, seed):
    want = json.loads((HERE / f"{name}-seed{seed}.json").read_text())
    got = golden_run(name, seed)
    rel = CROSS_CPU_REL if name in CPU_DEPENDENT else TOL
    for key in SUMMARY_KEYS:
        assert _close(got[key], want[key], rel), f"{key}: {got[key]} != {want[key]}"
    assert got["survey_stations"] == want["survey_stations"]
    assert len(got["transitions"]) == len(want["transitions"])
    for g, w in zip(got["transitions"], want["transitions"], strict=True):
        assert (g["from"], g["to"], g["reason"]) == (w["from"], w["to"], w["reason"])
        assert math.isclose(g["t"], w["t"], abs_tol=TOL)
    for key, w in want["fingerprint"].items():
        assert _close(got["fingerprint"][key], w, rel), (
            f"fingerprint {key}: {got['fingerprint'][key]} != {w}"
        )


def test_golden_nmpc_run_on_the_compiled_path_is_within_tolerance():
    pytest.importorskip("numba", reason="the compiled path needs numba (extra 'fast')")
    name, seed = "s3-noisy-nmpc-spline", 1
    want = json.loads((HERE / f"{name}-seed{seed}.json").read_text())
    got = golden_run(name, seed, nmpc_kernel="auto")
    if got["controller_kernel"] != "numba":
        pytest.skip("the compiled path is switched off (DRILLTWIN_JIT=0)")
    for key in ("finished", "final_mode", "fallbacks", "bent_angle_deg", "survey_stations"):
        assert got[key] == want[key], key
    for key in ("score_actual", "score_estimated"):
        assert abs(got[key] - want[key]) <= COMPILED_TOL_M, (key, got[key], want[key])
    for key in ("target_errors_actual", "target_errors_estimated"):
        np.testing.assert_allclose(got[key], want[key], rtol=0, atol=COMPILED_TOL_M)
    # the same modes in the same order (a reason quotes the depth, which may differ by 0.1 mm)
    modes = [(t["from"], t["to"]) for t in got["transitions"]]
    assert modes == [(t["from"], t["to"]) for t in want["transitions"]]
