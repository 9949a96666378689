"""Shadow mode's residuals on a healthy rig and on sensor faults (prints figures; not a test).

The emulated rig (a Twin on the simulated rig, as `drilltwin emulate-rig` runs it) and a
mirroring twin are stepped in lockstep in one process; every sample goes the way a D-WIS rig
sends it — the emulator's signals (`mapping.SignalEncoder`, its set-points included) back
through the link's conversion (`mapping.SampleConverter`) — without the sockets. Printed per
run: the largest |mean residual| over the alarm window on the healthy rig (WOB N, inclination °,
azimuth × sin(inc) °, depth cm) against the thresholds, the ticks with a shadow alarm, and, with
a fault, the first alarm after it came and on which signals.

    python3 benchmarks/bench_shadow.py [--seeds 1 2 3] [--scenario scenarios/…yaml]
        [--fault wob_bias|inc_drift] [--fault-at 200]
"""

from __future__ import annotations

import argparse
import math
import time
from collections import Counter

from server.riglink.mapping import RigMapping, SampleConverter, SignalEncoder, pitch_yaw
from server.session import mirror_scenario
from sim_core.config import load_scenario
from sim_core.frames import body_axis_i, inclination_azimuth
from sim_core.sensors import Measurement
from sim_core.telemetry import MEASURED_FIELDS
from sim_core.twin import Twin

WOB_BIAS_N = 50.0
INC_DRIFT_DEG_S = 0.2


class Lockstep:
    """A Source for the mirroring twin: each step runs the emulated rig one tick and converts
    its sample as a D-WIS link would."""

    def __init__(self, sc, seed: int, fault: str | None, fault_at_s: float):
        self.rig = Twin(sc, seed=seed)
        p = self.rig.params
        self.k_hm = p.k_hm_m_s_per_rpm
        mp = RigMapping()
        self.enc = SignalEncoder(mp, p.k_wc_n_m)
        self.conv = SampleConverter(mp, p.k_wc_n_m, p.k_hm_m_s_per_rpm)
        self.fault, self.fault_at = fault, fault_at_s
        self.name = "lockstep"

    def _sample(self) -> Measurement:
        f = self.rig.step()
        m = {k: float(getattr(f, k)) for k in MEASURED_FIELDS}
        if self.fault and f.t_s >= self.fault_at:
            if self.fault == "wob_bias":
                m["wob_n"] += WOB_BIAS_N
            else:
                inc, az = inclination_azimuth(body_axis_i(m["imu_theta"], m["imu_psi"]))
                inc += math.radians(INC_DRIFT_DEG_S) * (f.t_s - self.fault_at)
                m["imu_theta"], m["imu_psi"] = pitch_yaw(inc, az)
        values = {
            **self.enc.signals(f.t_s, m),
            "SurfaceRPMSetPoint": f.cmd_td_rpm,
            "TopOfStringVelocitySetPoint": f.cmd_hm_rpm * self.k_hm,
        }
        out = self.conv.to_measurement(1.0e9 + f.t_s, values)
        out.sp_td_rpm, out.sp_hm_rpm = f.cmd_td_rpm, f.cmd_hm_rpm
        return out

    def reset(self, seed=None) -> Measurement:
        return self._sample()

    def step(self, command) -> Measurement:
        return self._sample()

    def truth(self):
        return None

    def jam(self) -> None:
        pass


def run(sc, seed: int, fault: str | None, fault_at_s: float) -> None:
    src = Lockstep(sc, seed, fault, fault_at_s)
    twin = Twin(mirror_scenario(sc), source=src, seed=seed)
    c = sc.shadow
    peak = Counter()
    alarms = Counter()
    first = None
    first_by: dict[str, float] = {}
    wall0 = time.perf_counter()
    n = 0
    while not twin.done and not src.rig.done:
        f = twin.step()
        n += 1
        s = f.shadow
        now = {
            "wob": abs(s.mean_wob_n),
            "inc": abs(math.degrees(s.mean_inc_rad)),
            "az": abs(math.degrees(s.mean_az_rad) * math.sin(s.pred_inc_rad))
            if s.pred_inc_rad >= math.radians(c.az_min_inc_deg)
            else 0.0,
            "depth": abs(s.mean_depth_m) * 100.0,
        }
        healthy = fault is None or f.t_s < fault_at_s
        if healthy and f.t_s >= c.window_s:  # a full window, as the alarm reads it
            for k, v in now.items():
                peak[k] = max(peak[k], v)
        for a in s.alarms:
            alarms[a] += 1
        if fault and f.t_s >= fault_at_s and s.alarms and first is None:
            first = (f.t_s - fault_at_s, list(s.alarms))
        for a in s.alarms:
            first_by.setdefault(a, f.t_s - fault_at_s)
    wall = time.perf_counter() - wall0
    lim = f"limits WOB {c.wob_threshold_n:g} N, inc {c.inc_threshold_deg:g}°, az·sin {c.az_threshold_deg:g}°, depth {c.depth_threshold_m * 100:g} cm"
    print(
        f"{sc.name} seed {seed}{' fault ' + fault if fault else ''}: {n} ticks ({n * sc.dt_s:.0f} s"
        f" sim, {wall:.1f} s wall); healthy peak |mean| WOB {peak['wob']:.2f} N, inc "
        f"{peak['inc']:.2f}°, az·sin {peak['az']:.2f}°, depth {peak['depth']:.3f} cm ({lim}); "
        f"alarm ticks {dict(alarms) or 0}"
        + (f"; first alarm {first[0]:.1f} s after the fault on {first[1]}" if fault else "")
        + (f"; first alarm per signal (s after the fault) {first_by}" if fault else "")
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="scenarios/s3-competition-noisy.yaml")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--fault", choices=["wob_bias", "inc_drift"])
    ap.add_argument("--fault-at", type=float, default=200.0, help="sim time of the fault, s")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    for seed in args.seeds:
        run(sc, seed, args.fault, args.fault_at)


if __name__ == "__main__":
    main()
