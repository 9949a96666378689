"""Speed of the MPC, the NMPC and the NMPC path planner (SPEC §7; aims: NMPC median ≤ 1 ms and
p95 ≤ 3 ms a solve at horizon ≥ 10, a full S3 run with NMPC ≥ 1,000× real time, steering no
worse).

    python benchmarks/bench_mpc_speed.py [--horizons 10 20] [--seed 1] [--frames] [--codegen]

For each setting, one full S3 noisy run (NMPC path, the scenario `s3-noisy-nmpc-nmpc`): per-step
solve time median and p95 over the run's solves, both wall-clock (what the loop waits) and CPU
time of the solving thread (what a busy shared machine inflates less), the fallback count, the
run's real-time factor (the whole loop: plant, EKF, supervisor, tracker and controller; headless
as the planner's sweeps run, `--frames` for a run with every Frame) in wall-clock time and in
the run's CPU time (simulated seconds per CPU second: what the load of a shared machine
inflates less) and the score. The NMPC rows
are "before" (the SQP's condensed QP by daqp, its data from one CasADi Function in the virtual
machine: the pure path, `mpc.nmpc_kernel: pure`) and "after" (the same SQP with the shooting and
the condensing compiled by numba: the compiled path, the default when numba is installed)
measured in the same process, then the options: the sparse QP by qrqp, qpOASES, the real-time
iteration (1 SQP iteration), ipopt and the linear MPC. `--codegen` also times CasADi's C code
generation of the pure path's data Function compiled by gcc (-O1). Printed figures, not a test;
the machine is shared, so compare rows of one run.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BEFORE = {"nmpc_qp": "condensed", "nmpc_qp_solver": "daqp", "max_iter": 3, "nmpc_kernel": "pure"}
AFTER = {**BEFORE, "nmpc_kernel": "auto"}


def scenario(kind: str, mpc: dict):
    from sim_core.config import load_scenario

    sc = load_scenario(ROOT / "scenarios" / f"s3-noisy-{kind}-nmpc.yaml")
    ctrl = sc.controller.model_copy(update={"mpc": sc.controller.mpc.model_copy(update=mpc)})
    return sc.model_copy(update={"controller": ctrl})


def run(kind: str, mpc: dict, seed: int, headless: bool = True) -> dict:
    from sim_core.twin import Twin

    tw = Twin(scenario(kind, mpc), seed=seed)
    wall: list[float] = []
    cpu: list[float] = []
    solve = tw.directional._solve

    def timed_solve(data):  # wall and CPU time of the solve (CPU: what other processes leave)
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            return solve(data)
        finally:
            cpu.append(time.thread_time() - c0)
            wall.append(time.perf_counter() - t0)

    tw.directional._solve = timed_solve
    c0 = time.thread_time()
    res = tw.run(headless=headless)
    run_cpu = time.thread_time() - c0
    ms = 1e3 * np.array(wall)
    cms = 1e3 * np.array(cpu)
    return {
        "median_ms": float(np.median(ms)),
        "p95_ms": float(np.percentile(ms, 95)),
        "cpu_median_ms": float(np.median(cms)),
        "cpu_p95_ms": float(np.percentile(cms, 95)),
        "solves": len(ms),
        "kernel": res.summary["controller_kernel"] or "-",
        "rtf_cpu": res.summary["sim_time_s"] / run_cpu,  # simulated s per CPU s of the run
        **{k: res.summary[k] for k in ("score_actual", "fallbacks", "realtime_factor")},
    }


def codegen(n: int) -> None:
    """Generate C for the NMPC's SQP-data Function, compile it, compare its speed to the VM."""
    import casadi as ca

    from sim_core.control.mpc_common import NzBuffer
    from sim_core.twin import Twin

    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        print("codegen: no C compiler")
        return
    sc = scenario("nmpc", {**BEFORE, "prediction_horizon": n, "control_horizon": min(5, n)})
    vm = Twin(sc, seed=1).directional.sqp_data
    fn = vm.fn
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "nmpc_sqp.c"
        t0 = time.perf_counter()
        fn.generate(str(src.name), {"with_header": False})
        Path(src.name).replace(src)
        t1 = time.perf_counter()
        size_kb = src.stat().st_size // 1024
        lib = Path(tmp) / "nmpc_sqp.so"
        subprocess.run([cc, "-O1", "-shared", "-fPIC", str(src), "-o", str(lib)], check=True)
        t2 = time.perf_counter()
        comp = NzBuffer(ca.external(fn.name(), str(lib)))
        rng = np.random.default_rng(0)
        for buf in (vm, comp):
            buf.args[0][:] = rng.normal(size=buf.args[0].size) * 0.01
            buf.args[1][:] = 1.0
            buf.args[2][:] = 0.5
        times = {}
        for name, buf in (("vm", vm), ("c", comp)):
            buf()
            t = []
            for _ in range(200):
                s = time.perf_counter()
                buf()
                t.append(time.perf_counter() - s)
            times[name] = 1e6 * float(np.median(t))
    print(
        f"codegen N={n}: {fn.n_instructions()} SX instructions, C source "
        f"{size_kb} kB, generate {t1 - t0:.1f} s, "
        f"gcc -O1 {t2 - t1:.1f} s; one evaluation: VM {times['vm']:.0f} µs, "
        f"compiled {times['c']:.0f} µs"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--horizons", type=int, nargs="+", default=[10, 20])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--codegen", action="store_true", help="also time C code generation")
    ap.add_argument("--frames", action="store_true", help="runs with every Frame (not headless)")
    a = ap.parse_args()

    from sim_core.config import load_scenario
    from sim_core.model import ModelParams
    from sim_core.planning.nmpc_path import plan

    sc = load_scenario(ROOT / "scenarios" / "s3-noisy-nmpc-nmpc.yaml")
    kick = np.array([0.0, 0.0, sc.operation.pilot_depth_m])
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        r = plan(kick, np.asarray(sc.targets), ModelParams.from_scenario(sc), 0.85, 0.02)
        times.append(time.perf_counter() - t0)
    print(
        f"NMPC path plan S3 (5.1°, slide ≤ 0.85): {np.median(times):.2f} s median of 3 "
        f"({r.guesses} initial guesses), cost {r.cost_m:.4f} m"
    )
    t0 = time.perf_counter()
    from sim_core.control.nmpc_kernels import jit_kernels

    kern = jit_kernels()
    print(
        "compiled kernels: "
        + ("none (numba missing or DRILLTWIN_JIT=0)" if kern is None else "numba")
        + f", imported in {time.perf_counter() - t0:.1f} s"
    )
    settings = []
    for n in a.horizons:
        base = {"prediction_horizon": n, "control_horizon": min(5, n)}
        settings += [
            ("nmpc", "before: pure path (CasADi VM)", {**base, **BEFORE}),
            ("nmpc", "after: compiled path (numba)", {**base, **AFTER}),
        ]
        if n == a.horizons[0]:
            settings += [
                ("nmpc", "sparse QP, qrqp (pure)", {**base, **BEFORE, "nmpc_qp": "sparse"}),
                ("nmpc", "compiled, qpOASES", {**base, **AFTER, "nmpc_qp_solver": "qpoases"}),
                ("nmpc", "compiled, real-time iteration", {**base, **AFTER, "max_iter": 1}),
                ("nmpc", "ipopt", {**base, "nlp_solver": "ipopt"}),
                ("mpc", "linear MPC, qrqp", {**base, "qp_solver": "qrqp"}),
            ]
    headless = not a.frames
    print(
        f"S3 noisy + NMPC path, seed {a.seed}, {'headless' if headless else 'every Frame'}\n"
        f"{'controller':8s} {'N':>3s} {'setting':32s} {'kernel':6s} {'median ms':>9s} "
        f"{'p95 ms':>7s} {'CPU med':>7s} {'CPU p95':>7s} {'fallbacks':>9s} {'RTF':>6s} "
        f"{'RTF CPU':>7s} {'score m':>8s}"
    )
    results = {}
    for kind, label, mpc in settings:
        r = run(kind, mpc, a.seed, headless)
        results[(label, mpc["prediction_horizon"])] = r
        print(
            f"{kind:8s} {mpc['prediction_horizon']:3d} {label:32s} {r['kernel']:6s} "
            f"{r['median_ms']:9.2f} {r['p95_ms']:7.2f} {r['cpu_median_ms']:7.2f} "
            f"{r['cpu_p95_ms']:7.2f} {r['fallbacks']:9d} {r['realtime_factor']:6.0f} "
            f"{r['rtf_cpu']:7.0f} {r['score_actual']:8.4f}",
            flush=True,
        )
    for n in a.horizons:
        b = results[("before: pure path (CasADi VM)", n)]
        f = results[("after: compiled path (numba)", n)]
        print(
            f"N={n}: after/before median solve {f['median_ms'] / b['median_ms']:.2f} "
            f"(CPU {f['cpu_median_ms'] / b['cpu_median_ms']:.2f}), "
            f"p95 {f['p95_ms'] / b['p95_ms']:.2f}, real-time factor "
            f"{f['realtime_factor'] / b['realtime_factor']:.2f}× "
            f"(CPU {f['rtf_cpu'] / b['rtf_cpu']:.2f}×, same run)"
        )
    if a.codegen:
        codegen(a.horizons[0])


if __name__ == "__main__":
    main()
