"""Where the guidance's |ΔDLS required| (estimate against truth) comes from, over seeds of S3.

    python3 benchmarks/bench_guidance_floor.py [--seeds 20] [--scenario s3-competition-noisy]

The plant adds process noise N(0, w_pos·dt) to the bit position every drilling tick (thesis
§7.4.1): a random walk of the true bit that no sensor of the rig sees (the IMU reads attitude,
the encoder and load cell the measured depth, a survey station's position follows from its
inclination and azimuth by minimum curvature). This script records that walk as the plant draws
it and compares, over the directional section (next target more than 10 cm away, the
truth's distance), the guidance for the next target from:
- the estimate (bit and hole direction of the twin), as the rig floor shows it;
- the estimate with the true hole direction (the position's share) and the true bit with the
  estimate's hole direction (the direction's share);
- the truth less the walk (an estimator that knew everything but the unobservable walk: the
  floor any estimator of this rig can reach);
- the estimate plus the walk (what this filter would give if the walk were seen).
Prints the median |ΔDLS required| (°/m) of each and the median position errors (mm).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from sim_core import rig_floor  # noqa: E402
from sim_core.config import load_scenario  # noqa: E402
from sim_core.frames import control_to_inertial  # noqa: E402
from sim_core.guidance import guidance_for_targets  # noqa: E402
from sim_core.twin import Twin  # noqa: E402


class WalkRecorder:
    """Wraps the plant's generator and sums the position draws (the second normal of size 3
    of a drilling tick; the first is the Euler-angle noise)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.walk_c = np.zeros(3)
        self._draws = 0

    def normal(self, loc=0.0, scale=1.0, size=None):
        v = self.rng.normal(loc, scale, size)
        if size == 3:
            self._draws += 1
            if self._draws % 2 == 0:
                self.walk_c = self.walk_c + v
        return v

    def __getattr__(self, name):
        return getattr(self.rng, name)


def one_run(sc, seed: int, rows: dict[str, list[float]]) -> None:
    tw = Twin(sc, seed=seed)
    rec = WalkRecorder(tw.source.plant.rng)
    tw.source.plant.rng = rec
    fixes = []
    update = tw.rig_floor.update

    def recording_update(tick, est, fix, log):
        update(tick, est, fix, log)
        if tick % rig_floor.GUIDANCE_EVERY == 0 and fix.true_bit_i is not None:
            fixes.append((tick, tw.rig_floor.next_target, fix, rec.walk_c.copy()))

    tw.rig_floor.update = recording_update
    res = tw.run()
    targets = res.info.targets_i
    dls = tw.store.params.dls_rad_m

    def dls_to(p, t, k):
        return guidance_for_targets(p, t, targets, dls)[k].dls_required_deg_m

    for tick, k, fix, walk_c in fixes:
        if res.frames[tick].mode != "DIRECTIONAL_DRILLING" or k >= len(targets):
            continue
        g_true = guidance_for_targets(fix.true_bit_i, fix.true_tangent_i, targets, dls)[k]
        if g_true.distance_3d_m <= 0.10:
            continue
        walk_i = control_to_inertial(walk_c)
        pe, te, pt, tt = fix.bit_i, fix.tangent_i, fix.true_bit_i, fix.true_tangent_i
        ref = g_true.dls_required_deg_m
        rows["estimate"].append(abs(dls_to(pe, te, k) - ref))
        rows["estimate position, true direction"].append(abs(dls_to(pe, tt, k) - ref))
        rows["true position, estimate direction"].append(abs(dls_to(pt, te, k) - ref))
        rows["truth less the walk (floor)"].append(abs(dls_to(pt - walk_i, tt, k) - ref))
        rows["estimate plus the walk"].append(abs(dls_to(pe + walk_i, te, k) - ref))
        rows["|estimate − truth| mm"].append(1000 * float(np.linalg.norm(pe - pt)))
        rows["|walk| mm"].append(1000 * float(np.linalg.norm(walk_i)))
        rows["|estimate + walk − truth| mm"].append(1000 * float(np.linalg.norm(pe + walk_i - pt)))
        rows["|Δ hole direction| deg"].append(
            math.degrees(math.acos(max(-1.0, min(1.0, float(te @ tt)))))
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--scenario", default="s3-competition-noisy")
    args = ap.parse_args()
    sc = load_scenario(ROOT / "scenarios" / f"{args.scenario}.yaml")
    rows: dict[str, list[float]] = {
        k: []
        for k in (
            "estimate",
            "estimate position, true direction",
            "true position, estimate direction",
            "truth less the walk (floor)",
            "estimate plus the walk",
            "|estimate − truth| mm",
            "|walk| mm",
            "|estimate + walk − truth| mm",
            "|Δ hole direction| deg",
        )
    }
    for seed in range(args.seeds):
        one_run(sc, seed, rows)
    n = len(rows["estimate"])
    print(f"{args.scenario}, {args.seeds} seeds, {n} guidance refreshes (next target > 10 cm)")
    print(f"w_pos = {sc.noise.w_pos:g} m²/s, w_omega = {sc.noise.w_omega:g} rad²/s")
    for name, vals in rows.items():
        unit = "" if name.startswith("|") else " °/m  median |ΔDLS required|"
        print(f"  {name:38s} {statistics.median(vals):7.3f}{unit}")


if __name__ == "__main__":
    main()
