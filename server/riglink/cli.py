"""`drilltwin emulate-rig`: the simulated rig served over OPC UA, WITS0 or JSON lines.

    drilltwin emulate-rig --protocol opcua|wits0|json [--port N] [--scenario F] [--seed S]
                          [--speed K] [--fault KIND ...] [--fault-every N] [--udp HOST:PORT]
                          [--control] [--raw-imu]

It prints the URL a link connects to (`drilltwin: rig emulator … serving URL`) and runs until
interrupted (SIGINT/SIGTERM) or `--duration` seconds have passed.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import socket
import sys

from server.riglink.faults import FAULTS, FaultPlan

EXIT_USAGE = 2
DEFAULT_PORTS = {"opcua": 4840, "wits0": 5001, "json": 8765}


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add `emulate-rig` to the drilltwin command line."""
    e = subparsers.add_parser(
        "emulate-rig", help="serve the simulated rig over OPC UA, WITS0 or JSON (a virtual rig)"
    )
    e.add_argument(
        "--protocol",
        required=True,
        choices=sorted(DEFAULT_PORTS),
        help=f"what to serve the rig's signals as: {', '.join(sorted(DEFAULT_PORTS))}",
    )
    e.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine)"
    )
    e.add_argument("--port", type=int, help="port (default opcua 4840, wits0 5001, json 8765)")
    e.add_argument("--scenario", help="scenario YAML (default: S3 with full noise)")
    e.add_argument("--seed", type=int, help="override the scenario's seed")
    e.add_argument("--speed", type=float, default=1.0, help="real time × speed (default 1)")
    e.add_argument(
        "--fault",
        action="extend",
        nargs="+",
        default=[],
        choices=FAULTS,
        metavar="KIND",
        help=f"inject faults in turn: {', '.join(FAULTS)}",
    )
    e.add_argument("--fault-every", type=int, default=50, help="samples between faults (50)")
    e.add_argument("--mapping", help="mapping YAML (names, units, datum) for the served signals")
    e.add_argument(
        "--raw-imu",
        action="store_true",
        help="serve the downhole tool's raw accelerometer and magnetometer instead of "
        "inclination, azimuth and tool faces (opcua: AccelerometerX/Y/Z, MagnetometerX/Y/Z; "
        "json: acc_b, mag_b)",
    )
    e.add_argument(
        "--udp", metavar="HOST:PORT", help="json: also send every line to this UDP address"
    )
    e.add_argument("--truth-log", help="write what was sent and the simulated truth (JSON lines)")
    e.add_argument("--duration", type=float, help="stop after this many seconds of wall time")
    e.add_argument(
        "--control",
        action="store_true",
        help="a client's set-points drive the rig (OPC UA set-point nodes writable; JSON command "
        "lines) instead of the emulator's own controller",
    )
    e.add_argument(
        "--clock-origin",
        type=float,
        metavar="UTC_S",
        help="the rig clock reads origin + speed × (wall − origin), UNIX s (default: the start, "
        "so at ×1 the wall clock); give the same origin to a restarted emulator and its clock "
        "goes on from where it was, as a restarted rig's does",
    )
    e.set_defaults(func=main)
    return e


def _fail(msg: str) -> int:
    print(f"drilltwin: error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def _port_free(host: str, port: int) -> bool:
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the servers bind
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def _scenario(args):
    from server import resources
    from sim_core.config import ScenarioError, load_scenario

    path = args.scenario or resources.bundled_scenarios().get(resources.DEFAULT_SCENARIO)
    if path is None:
        raise ScenarioError(f"the bundled scenario '{resources.DEFAULT_SCENARIO}' was not found")
    return load_scenario(path)


def _publisher(args, mapping, port: int):
    if args.protocol == "opcua":
        from server.riglink.opcua import OpcUaRigServer

        return OpcUaRigServer(mapping, args.host, port, control=args.control)
    if args.protocol == "wits0":
        from server.riglink.wits0 import Wits0Server

        return Wits0Server(mapping, args.host, port)
    from server.riglink.jsonlines import JsonWsServer

    return JsonWsServer(args.host, port, udp_target=args.udp)


def main(args: argparse.Namespace) -> int:
    """Run the emulator until interrupted; exit code 2 with a message for bad input."""
    from server.riglink.mapping import MappingError, load_mapping
    from sim_core.config import ScenarioError

    try:
        sc = _scenario(args)
        mapping = load_mapping(args.mapping)
        plan = FaultPlan(args.fault, args.fault_every)
    except (ScenarioError, MappingError, ValueError) as exc:
        return _fail(str(exc))
    if not 0.1 <= args.speed <= 200:
        return _fail("--speed: must be between 0.1 and 200")
    if args.udp and args.protocol != "json":
        return _fail("--udp: only with --protocol json")
    if args.control and args.protocol == "wits0":
        return _fail("--control: WITS0 is a one-way feed; use --protocol opcua or json")
    if args.raw_imu and args.protocol == "wits0":
        return _fail("--raw-imu: WITS0 has no items for raw sensors (use opcua or json)")
    if args.raw_imu:
        mapping = mapping.model_copy(update={"attitude": "raw"})
    port = args.port if args.port is not None else DEFAULT_PORTS[args.protocol]
    if not _port_free(args.host, port):
        return _fail(f"--port: {args.host}:{port} is already in use")
    from server.riglink.emulator import RigEmulator

    pub = _publisher(args, mapping, port)
    emu = RigEmulator(
        sc,
        pub,
        seed=args.seed,
        speed=args.speed,
        faults=plan,
        mapping=mapping,
        truth_log=args.truth_log,
        control=args.control,
        clock_origin=args.clock_origin,
    )

    def ready() -> None:
        faults = f", faults {', '.join(plan.kinds)} every {plan.every}" if plan.kinds else ""
        faults += ", driven by a client's set-points" if args.control else ""
        print(
            f"drilltwin: rig emulator '{sc.name}' (seed {emu.twin.seed}, ×{args.speed:g}{faults}) "
            f"serving {pub.url}",
            file=sys.stderr,
            flush=True,
        )

    import asyncio  # the event loop only when emulating (not for --help)

    async def go() -> None:
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(NotImplementedError):
                loop.add_signal_handler(sig, emu.stop_event.set)
        await emu.run(on_ready=ready, duration_s=args.duration)

    try:
        asyncio.run(go())
    except OSError as exc:
        return _fail(f"--port: cannot serve on {args.host}:{port} ({exc.strerror or exc})")
    return 0
