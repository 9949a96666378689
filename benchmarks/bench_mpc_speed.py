"""Speed of the MPC, the NMPC and the NMPC path planner (SPEC §7; aims: NMPC median ≤ 1 ms and
p95 ≤ 3 ms a solve at horizon ≥ 10, a full S3 run with NMPC ≥ 1,000× real time, steering no
worse).

    python benchmarks/bench_mpc_speed.py [--horizons 10 20] [--seed 1] [--frames] [--codegen]
    python benchmarks/bench_mpc_speed.py --today   # only the "today" setting (see TODAY)

For each setting, one full S3 noisy run (NMPC path, the scenario `s3-noisy-nmpc-nmpc`; a first
run, not shown, warms numba's and CasADi's first calls up): per-step solve time median and p95
over the run's solves, both wall-clock (what the loop waits) and CPU time of the solving thread
(what a busy shared machine inflates less), SQP iterations a solve, the fallback count, the
run's real-time factor (the whole loop: plant, EKF, supervisor, tracker and controller; headless
as the planner's sweeps run, `--frames` for a run with every Frame) in wall-clock time and in
the run's CPU time (simulated seconds per CPU second) and the score. Then where the default
run's CPU time goes (the solves, the controller's work around them, the rest of the loop, the
build: the NMPC path's plan and the controller's set-up).

The rows: the default (2 SQP iterations a solve, warm-started one sample time on) on the
compiled path (numba) and the pure path (CasADi's virtual machine), then the options: the
real-time iteration (1 iteration), 3 iterations, qpOASES, the sparse QP by qrqp, ipopt and the
linear MPC. TODAY holds the figures before the compiled path's SQP iteration went into two
kernel calls and its QPs to the box solver (the default setting on main at 992d643: the same
loop), measured by this script's `--today` with that commit's code on the path, in the same
sitting as the README's table, printed beside the new ones. `--codegen` also times CasADi's
C code generation of the pure path's data Function compiled by gcc (-O1). Printed figures, not a
test; the machine is shared, so compare rows of one run.
"""

from __future__ import annotations

import argparse
import importlib
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = {"nmpc_qp": "condensed", "nmpc_qp_solver": "daqp", "max_iter": 2, "nmpc_kernel": "auto"}
PURE = {**DEFAULT, "nmpc_kernel": "pure"}
TODAY_SETTING = DEFAULT  # the default before (compiled, 2 SQP iterations, daqp's QPs)
TODAY_LABEL = "before: compiled, 2 iter. (992d643)"
# `--today` with the code of 992d643 (PYTHONPATH=<checkout> python <this script> --today),
# seed 1, headless, load average ~2.3 on the two shared cores, just before the README's run:
# horizon → (median ms, p95 ms, CPU median ms, CPU p95 ms, × real time wall, × real time CPU,
# score m)
TODAY: dict[int, tuple[float, ...]] = {
    10: (1.65, 2.29, 1.63, 2.27, 154, 155, 0.0242),
    20: (2.35, 4.27, 2.34, 4.21, 153, 154, 0.0101),
}


def scenario(kind: str, mpc: dict):
    from sim_core.config import load_scenario

    sc = load_scenario(ROOT / "scenarios" / f"s3-noisy-{kind}-nmpc.yaml")
    ctrl = sc.controller.model_copy(update={"mpc": sc.controller.mpc.model_copy(update=mpc)})
    return sc.model_copy(update={"controller": ctrl})


def run(kind: str, mpc: dict, seed: int, headless: bool = True) -> dict:
    from sim_core.twin import Twin

    c0 = time.thread_time()
    tw = Twin(scenario(kind, mpc), seed=seed)
    build_cpu = time.thread_time() - c0
    wall: list[float] = []
    cpu: list[float] = []
    iters: list[int] = []
    solve = tw.directional._solve
    step = tw.directional.step
    ctrl_cpu = [0.0]

    def timed_solve(data):  # wall and CPU time of the solve (CPU: what other processes leave)
        t0, c0 = time.perf_counter(), time.thread_time()
        try:
            res = solve(data)
            iters.append(res.iterations)
            return res
        finally:
            cpu.append(time.thread_time() - c0)
            wall.append(time.perf_counter() - t0)

    def timed_step(ctx):  # the controller's whole tick (its solves and the work around them)
        c0 = time.thread_time()
        try:
            return step(ctx)
        finally:
            ctrl_cpu[0] += time.thread_time() - c0

    tw.directional._solve = timed_solve
    tw.directional.step = timed_step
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
        "iterations": float(np.mean(iters)) if iters else 0.0,
        "kernel": res.summary["controller_kernel"] or "-",
        "rtf_cpu": res.summary["sim_time_s"] / run_cpu,  # simulated s per CPU s of the run
        "run_cpu_s": run_cpu,
        "solve_cpu_s": float(np.sum(cpu)),
        "controller_cpu_s": ctrl_cpu[0],
        "build_cpu_s": build_cpu,
        "ticks": round(res.summary["sim_time_s"] / tw.sc.dt_s),
        **{
            k: res.summary[k]
            for k in ("score_actual", "fallbacks", "realtime_factor", "sim_time_s")
        },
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
    sc = scenario("nmpc", {**PURE, "prediction_horizon": n, "control_horizon": min(5, n)})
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


def _row(kind: str, n: int, label: str, r: dict) -> str:
    return (
        f"{kind:8s} {n:3d} {label:36s} {r['kernel']:6s} {r['median_ms']:9.2f} {r['p95_ms']:7.2f} "
        f"{r['cpu_median_ms']:7.2f} {r['cpu_p95_ms']:7.2f} {r['iterations']:5.2f} "
        f"{r['fallbacks']:9d} {r['realtime_factor']:6.0f} {r['rtf_cpu']:7.0f} "
        f"{r['score_actual']:8.4f}"
    )


def _today_row(n: int) -> str:
    med, p95, cmed, cp95, rtf, rtf_cpu, score = TODAY[n]
    return (
        f"{'nmpc':8s} {n:3d} {TODAY_LABEL:36s} {'numba':6s} {med:9.2f} "
        f"{p95:7.2f} {cmed:7.2f} {cp95:7.2f} {2.0:5.2f} {0:9d} {rtf:6.0f} {rtf_cpu:7.0f} "
        f"{score:8.4f}"
    )


def _split(r: dict) -> str:
    """Where the run's CPU time goes (one run of the default)."""
    outside = r["controller_cpu_s"] - r["solve_cpu_s"]
    rest = r["run_cpu_s"] - r["controller_cpu_s"]
    ticks = max(r["ticks"], 1)
    return (
        f"split of the default run (N={r['n']}, CPU s): {r['solves']} solves "
        f"({r['iterations']:.2f} SQP iterations each) {r['solve_cpu_s']:.3f} "
        f"({1e3 * r['solve_cpu_s'] / max(r['solves'], 1):.3f} ms each); the controller around "
        f"them {outside:.3f}; the rest of the loop {rest:.3f} ({1e6 * rest / ticks:.0f} µs a "
        f"tick over {ticks} ticks); the run {r['run_cpu_s']:.3f} for {r['sim_time_s']:.0f} s "
        f"simulated; before it, the build (the controller, the NMPC path's plan as planned "
        f"before) {r['build_cpu_s']:.3f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--horizons", type=int, nargs="+", default=[10, 20])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--codegen", action="store_true", help="also time C code generation")
    ap.add_argument("--frames", action="store_true", help="runs with every Frame (not headless)")
    ap.add_argument("--today", action="store_true", help="only the setting TODAY was taken with")
    a = ap.parse_args()

    from sim_core.config import load_scenario
    from sim_core.model import ModelParams

    nmpc_path = importlib.import_module("sim_core.planning.nmpc_path")  # (the module)
    sc = load_scenario(ROOT / "scenarios" / "s3-noisy-nmpc-nmpc.yaml")
    kick = np.array([0.0, 0.0, sc.operation.pilot_depth_m])
    args = (kick, np.asarray(sc.targets), ModelParams.from_scenario(sc), 0.85, 0.02, 501)
    solve_plan = getattr(nmpc_path, "_solve_plan", nmpc_path.plan)  # (no cache before)
    times, cached = [], []
    for _ in range(3):
        t0 = time.perf_counter()
        r = solve_plan(*args)
        times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        nmpc_path.plan(*args)
        cached.append(time.perf_counter() - t0)
    print(
        f"NMPC path plan S3 (5.1°, slide ≤ 0.85): {np.median(times):.2f} s median of 3 "
        f"({r.guesses} initial guesses), cost {r.cost_m:.4f} m; a configuration planned "
        f"before (a run's build from the second on): {1e3 * np.median(cached):.1f} ms"
    )
    t0 = time.perf_counter()
    from sim_core.control.nmpc_kernels import jit_kernels

    kern = jit_kernels()
    print(
        "compiled kernels: "
        + ("none (numba missing or DRILLTWIN_JIT=0)" if kern is None else "numba")
        + f", imported in {time.perf_counter() - t0:.1f} s"
    )
    headless = not a.frames
    warm = {**DEFAULT, "prediction_horizon": a.horizons[0], "control_horizon": 5}
    run("nmpc", TODAY_SETTING if a.today else warm, a.seed, headless)  # warm-up, not shown
    settings = []
    for n in a.horizons:
        base = {"prediction_horizon": n, "control_horizon": min(5, n)}
        if a.today:
            settings.append(("nmpc", TODAY_LABEL, {**base, **TODAY_SETTING}))
            continue
        settings += [
            ("nmpc", "default: compiled, 2 iterations", {**base, **DEFAULT}),
            ("nmpc", "pure path (CasADi VM), 2 iterations", {**base, **PURE}),
        ]
        if n == a.horizons[0]:
            settings += [
                ("nmpc", "compiled, real-time iteration", {**base, **DEFAULT, "max_iter": 1}),
                ("nmpc", "compiled, 3 iterations", {**base, **DEFAULT, "max_iter": 3}),
                ("nmpc", "compiled, qpOASES", {**base, **DEFAULT, "nmpc_qp_solver": "qpoases"}),
                ("nmpc", "sparse QP, qrqp (pure)", {**base, **PURE, "nmpc_qp": "sparse"}),
                ("nmpc", "ipopt", {**base, "nlp_solver": "ipopt"}),
                ("mpc", "linear MPC, qrqp", {**base, "qp_solver": "qrqp"}),
            ]
    print(
        f"S3 noisy + NMPC path, seed {a.seed}, {'headless' if headless else 'every Frame'}\n"
        f"{'controller':8s} {'N':>3s} {'setting':36s} {'kernel':6s} {'median ms':>9s} "
        f"{'p95 ms':>7s} {'CPU med':>7s} {'CPU p95':>7s} {'iter':>5s} {'fallbacks':>9s} "
        f"{'RTF':>6s} {'RTF CPU':>7s} {'score m':>8s}"
    )
    results = {}
    for kind, label, mpc in settings:
        n = mpc["prediction_horizon"]
        if label.startswith("default") and n in TODAY and not a.today:
            print(_today_row(n))
        r = run(kind, mpc, a.seed, headless)
        results[(label, n)] = {**r, "n": n}
        print(_row(kind, n, label, r), flush=True)
    if a.today:
        return
    for n in a.horizons:
        f = results[("default: compiled, 2 iterations", n)]
        if n in TODAY:
            med, _, cmed, cp95, rtf, rtf_cpu, _ = TODAY[n]
            print(
                f"N={n}: default against before: median solve CPU {f['cpu_median_ms']:.2f} / "
                f"{cmed:.2f} ms, CPU p95 {f['cpu_p95_ms']:.2f} / {cp95:.2f} ms, real-time "
                f"factor {f['realtime_factor']:.0f} / {rtf:.0f} (CPU {f['rtf_cpu']:.0f} / "
                f"{rtf_cpu:.0f})"
            )
    print(_split(results[("default: compiled, 2 iterations", a.horizons[0])]))
    if a.codegen:
        codegen(a.horizons[0])


if __name__ == "__main__":
    main()
