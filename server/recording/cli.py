"""`drilltwin replay FILE [--speed K]` and `drilltwin export FILE --out DIR`."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from server.cli_options import add_listen_options

EXIT_USAGE = 2


def add_parsers(subparsers) -> None:
    """Add `replay` and `export` to the drilltwin command line."""

    r = subparsers.add_parser(
        "replay",
        help="play a recording back through the rig-floor page and the 3-D view (pause, "
        "speed and seek, also over REST)",
    )
    r.add_argument("file", help="recording (.sqlite)")
    r.add_argument("--speed", type=float, default=1.0, help="real time × speed (default 1)")
    add_listen_options(r)
    r.add_argument(
        "--print", action="store_true", help="print the run (a line a second) instead of serving it"
    )
    r.add_argument("--from", dest="from_s", type=float, default=None, help="--print: start at, s")
    r.add_argument("--json", action="store_true", help="--print: every Frame as a JSON line")
    r.set_defaults(func=cmd_replay)
    e = subparsers.add_parser("export", help="write the deliverables of a recording")
    e.add_argument("file", help="recording (.sqlite)")
    e.add_argument("--out", required=True, help="output directory")
    e.set_defaults(func=cmd_export)


def _fail(msg: str) -> int:
    print(f"drilltwin: error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def _open(path: str):
    from server.recording.store import Recording, RecordingError

    try:
        return Recording(path), None
    except RecordingError as exc:
        return None, str(exc)


def cmd_replay(args: argparse.Namespace) -> int:
    if not args.print and not args.json:
        return _serve_replay(args)
    from server.recording.replay import FrameReplay
    from server.schema import frame_to_wire

    if not 0 < args.speed <= 1000:
        return _fail("--speed: must be above 0 and at most 1000")
    rec, err = _open(args.file)
    if rec is None:
        return _fail(err)
    with rec:
        rp = FrameReplay(rec, speed=args.speed)
    if args.from_s is not None:
        rp.seek(args.from_s)
    last_line = -1.0
    while not rp.done:
        for f in rp.due():
            if args.json:
                print(json.dumps(frame_to_wire(f)), flush=True)
            elif f.t_s - last_line >= 1.0:
                last_line = f.t_s
                print(
                    f"t = {f.t_s:8.1f} s  {f.mode:<22} bit {f.est_bit_md_m:7.4f} m  "
                    f"WOB {f.wob_n:6.1f} N  inc {f.est_inc_rad * 57.29577951308232:5.2f}°",
                    flush=True,
                )
        time.sleep(0.02)
    return 0


def _serve_replay(args: argparse.Namespace) -> int:
    """The recording's Frames through the live service (pause, resume, speed as for a run)."""
    rec, err = _open(args.file)
    if rec is None:
        return _fail(err)
    with rec:
        info = rec.info
        if info is None:
            return _fail(f"{args.file}: the recording has no run information to replay")
        frames = list(rec.frames())
    if not frames:
        return _fail(f"{args.file}: the recording holds no Frames")
    from server.app import serve
    from sim_core.playback import FramePlayer

    args.runner = FramePlayer(info, frames)
    args.scenario_obj = info.scenario
    args.scenario = None
    args.demo = args.loop = False
    args.rig = None
    args.record = None
    return serve(args)


def cmd_export(args: argparse.Namespace) -> int:
    from server.recording.export import export

    rec, err = _open(args.file)
    if rec is None:
        return _fail(err)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return _fail(f"--out {out}: cannot create the directory ({exc.strerror})")
    with rec:
        files = export(rec, out)
    for p in files:
        print(p)
    return 0
