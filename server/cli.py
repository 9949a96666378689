"""`drilltwin` command line: run | serve | plan | …

Each subcommand imports what it needs when it runs (the simulation core for `run`, the web stack
for `serve`), so `drilltwin --help` starts at once. User mistakes (missing, unreadable or
non-UTF-8 file, schema errors, targets outside the competition envelope, an output directory
that cannot be written) print one clear message naming the field and exit with code 2, never a
traceback. A scenario argument is a file or the name of a bundled scenario.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from server.cli_options import add_listen_options

EXIT_USAGE = 2


def _fail(msg: str) -> int:
    print(f"drilltwin: error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def _progress_printer():
    def show(t: float, mode: str) -> None:
        if sys.stderr.isatty():
            print(f"\r  t = {t:7.1f} s  {mode:<22}", end="", file=sys.stderr, flush=True)
        elif int(t) % 100 == 0:
            print(f"  t = {t:7.1f} s  {mode}", file=sys.stderr, flush=True)

    return show


def cmd_run(args: argparse.Namespace) -> int:
    # the core (CasADi, SciPy) and the writers (matplotlib): only when running
    from server.downloads import ascii_filename
    from server.outputs.console import print_summary
    from server.outputs.run_files import write_outputs
    from server.resources import scenario_path
    from sim_core.config import ScenarioError, load_scenario, updated_scenario
    from sim_core.twin import Twin

    try:
        sc = load_scenario(scenario_path(args.scenario))
        if args.seed is not None:
            sc = updated_scenario(sc, {"seed": args.seed}, source="--seed")
    except ScenarioError as exc:
        return _fail(str(exc))
    out = Path(args.out) if args.out else Path("runs") / ascii_filename(sc.name)
    problem = writable_dir(out)  # before the run, not after it
    if problem:
        return _fail(f"--out {out}: {problem}")
    try:
        twin = Twin(sc)
    except ScenarioError as exc:
        return _fail(str(exc))
    print(f"drilltwin: running '{sc.name}' (seed {twin.seed}) …", file=sys.stderr)
    result = twin.run(progress=None if args.quiet else _progress_printer())
    if not args.quiet and sys.stderr.isatty():
        print(file=sys.stderr)
    files = write_outputs(result, out, plots=not args.no_plots, scenario=sc, concurrent=True)
    print_summary(result.summary, files)
    return 0


def writable_dir(out: Path) -> str | None:
    """Why `out` cannot take the run's files (None: it can); creates it if need be."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        return "exists and is not a directory"
    except OSError as exc:
        return f"cannot create the directory ({exc.strerror or exc})"
    if not out.is_dir():
        return "is not a directory"
    probe = out / ".drilltwin-write-test"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        return f"cannot write there ({exc.strerror or exc})"
    return None


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("drilltwin")
    except PackageNotFoundError:  # run from a source tree that is not installed
        return "unknown (not installed)"


def cmd_serve(args: argparse.Namespace) -> int:
    from server.app import serve  # the web stack: only when serving

    return serve(args)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="drilltwin", description="Digital twin of the Drillbotics miniature drilling rig."
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run a scenario headless and write results")
    r.add_argument(
        "scenario", help="scenario YAML file, or the name of a bundled one (e.g. s3-jam)"
    )
    r.add_argument("--out", help="output directory (default runs/<scenario name>)")
    r.add_argument("--seed", type=int, help="override the scenario's seed (0 to 2**32 - 1)")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r.add_argument("--quiet", action="store_true", help="no progress output")
    r.set_defaults(func=cmd_run)

    s = sub.add_parser("serve", help="serve the live twin (REST, rig-floor page, 3-D view)")
    s.add_argument(
        "--scenario",
        help="scenario YAML file, or the name of a bundled one (default: s3-competition-noisy, "
        "S3 with full noise)",
    )
    add_listen_options(s)
    s.add_argument(
        "--speed", type=float, default=10.0, help="real time × speed, 1 to 200 (default 10)"
    )
    s.add_argument(
        "--demo", action="store_true", help="demo switch: allow bent-angle changes at any time"
    )
    s.add_argument(
        "--loop", action="store_true", help="start the next run (next seed) when one finishes"
    )
    s.add_argument(
        "--token",
        help="control token that actions must present (default: $DRILLTWIN_TOKEN; generated "
        "and printed when --host is beyond loopback; none needed on loopback)",
    )
    s.add_argument(
        "--allow-origin",
        action="append",
        metavar="ORIGIN",
        help="another web origin (http://host:port) allowed to send actions; repeatable",
    )
    s.add_argument(
        "--rig",
        metavar="URL",
        help="mirror a connected rig: opc.tcp://…, wits0://host:port, serial:///dev/…, ws://…, udp://…",
    )
    s.add_argument("--rig-mapping", metavar="FILE", help="the rig's signal names and units (YAML)")
    s.add_argument(
        "--control", action="store_true", help="with --rig: write set-points (default read-only)"
    )
    s.add_argument("--record", metavar="DIR", help="record every run to DIR/<run>.sqlite")
    s.set_defaults(func=cmd_serve)

    from server.riglink.cli import add_parser as add_emulate_rig

    add_emulate_rig(sub)
    from server.recording.cli import add_parsers as add_recording

    add_recording(sub)
    from server.planner.cli import add_parser as add_plan

    add_plan(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("drilltwin: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
