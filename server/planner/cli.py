"""`drilltwin plan`: rank the competition-day options for a set of targets.

    drilltwin plan --targets '[[0,0,0.2],[0.07,0,0.5],[0.2,0.05,0.8]]' | --scenario FILE
        [--bent-angles 3,4,5.1,6,8] [--paths spline,circle,nmpc] [--controllers pid,mpc,nmpc]
        [--seeds 20] [--screen-seeds 3] [--top-k 3] [--noise realistic|none]
        [--tolerance 0.019] [--workers N] [--ray ADDRESS|auto] [--out DIR] [--cache DIR]

Bad input prints one message naming the flag and exits with 2; Ctrl-C stops the workers, leaves
a valid partial plan.json and exits with 130.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from server.planner.errors import PlanError

if TYPE_CHECKING:  # pragma: no cover
    from server.planner.request import PlanSettings

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

#: request fields → the flags that set them (for messages)
FLAGS = {
    "bent_angles": "--bent-angles",
    "screen_seeds": "--screen-seeds",
    "top_k": "--top-k",
    "first_seed": "--first-seed",
    "tolerance_m": "--tolerance",
    "paths": "--paths",
    "controllers": "--controllers",
    "seeds": "--seeds",
    "noise": "--noise",
    "targets": "--targets",
    "scenario": "--scenario",
}


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add `plan` to the `drilltwin` subcommands."""
    p = subparsers.add_parser(
        "plan",
        help="rank bent angle × path × controller for a set of targets (many closed-loop runs)",
        description=__doc__.split("\n\n")[0],
    )
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--targets", help="JSON list [[x, y, z], …] in {I} (north, east, down), m")
    what.add_argument("--scenario", help="a scenario YAML whose targets and settings are the base")
    p.add_argument("--bent-angles", default="3,4,5.1,6,8", help="the bent subs to try, °")
    p.add_argument("--paths", default="spline,circle,nmpc", help="of spline, circle, nmpc")
    p.add_argument("--controllers", default="pid,mpc,nmpc", help="of pid, mpc, nmpc")
    p.add_argument("--seeds", default="20", help="noise seeds per confirmed option")
    p.add_argument("--screen-seeds", default="3", help="seeds per option in the screen")
    p.add_argument("--top-k", default="3", help="options confirmed with all the seeds")
    p.add_argument("--first-seed", default="1", help="seeds are N, N+1, …")
    p.add_argument("--noise", default="realistic", help="realistic (thesis §8.3.3) or none")
    p.add_argument("--tolerance", default=None, help="hit radius per target, m (one or a list)")
    p.add_argument("--workers", default=None, help="local worker processes (default: all CPUs)")
    p.add_argument("--ray", default=None, metavar="ADDRESS", help="run on a Ray cluster (or auto)")
    p.add_argument("--out", default=None, help="output directory (default plans/<name>)")
    p.add_argument("--cache", default=None, help="run cache directory (default <out>/cache)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=main)
    return p


def _fail(msg: str) -> int:
    print(f"drilltwin: error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def _flagged(msg: str) -> str:
    """A request message with its field names spelled as the flags."""
    msg = msg.replace(": (top level)", "")
    for field, flag in FLAGS.items():
        msg = re.sub(rf"(?<![\w-]){field}(?=[.:\[ ])", flag, msg, count=1)
    return msg


def _list(flag: str, text: str, kind=str) -> list:
    items = [t.strip() for t in str(text).split(",") if t.strip()]
    if not items:
        raise PlanError(f"{flag}: empty")
    try:
        return [kind(t) for t in items]
    except ValueError:
        raise PlanError(f"{flag}: {text!r} is not a list of numbers") from None


def _int(flag: str, text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise PlanError(f"{flag}: {text!r} is not a whole number") from None


def request_data(args: argparse.Namespace) -> dict:
    """The REST-shaped request from the flags (PlanError for what cannot even be parsed)."""
    data: dict = {
        "bent_angles": _list("--bent-angles", args.bent_angles, float),
        "paths": _list("--paths", args.paths),
        "controllers": _list("--controllers", args.controllers),
        "seeds": _int("--seeds", args.seeds),
        "screen_seeds": _int("--screen-seeds", args.screen_seeds),
        "top_k": _int("--top-k", args.top_k),
        "first_seed": _int("--first-seed", args.first_seed),
        "noise": args.noise,
    }
    if args.tolerance is not None:
        data["tolerance_m"] = _list("--tolerance", args.tolerance, float)
    if args.targets is not None:
        try:
            data["targets"] = json.loads(args.targets)
        except ValueError:
            raise PlanError(f"--targets: not a JSON list of [x, y, z]: {args.targets!r}") from None
    else:
        from sim_core.config import ScenarioError, load_scenario

        try:
            sc = load_scenario(args.scenario)
        except ScenarioError as exc:
            raise PlanError(f"--scenario: {exc}") from None
        data["scenario"] = sc.model_dump(mode="json")
    return data


def _settings(args: argparse.Namespace) -> PlanSettings:
    from server.planner.request import parse_request

    data = request_data(args)
    try:
        return parse_request(data)
    except PlanError as exc:
        raise PlanError(_flagged(str(exc))) from None


def _progress_bar(quiet: bool):
    if quiet:
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=1, unit="run", file=sys.stderr, dynamic_ncols=True, smoothing=0.1)

    def show(done: int, total: int, what: str) -> None:
        bar.total = total
        bar.set_postfix_str(what, refresh=False)
        bar.update(done - bar.n)

    return show, bar


def print_ranking(doc: dict, out: Path, limit: int = 10) -> None:
    """The head of the ranked table, the recommendation and the files."""
    n_t = len(doc["targets"])
    print(f"{'#':>2} {'option':<22} {'stage':<9} {'runs':>4} {'median':>8} {'p90':>8} {'worst':>8} "
          f"{'floor':>7}  per-target median / within tol.   fb  safety")  # fmt: skip
    for r in doc["ranking"][:limit]:

        def f(v, w=8):
            return f"{v:{w}.4f}" if v is not None else f"{'-':>{w}}"

        tm = r.get("target_median_m") or [None] * n_t
        tw = r.get("target_within_tolerance") or [0.0] * n_t
        per = " ".join(
            f"{(m if m is not None else float('nan')):.3f}/{w:.0%}"
            for m, w in zip(tm, tw, strict=True)
        )
        print(f"{r['rank']:>2} {r['option']['key']:<22} {r['stage']:<9} {r.get('runs', 0):>4} "
              f"{f(r.get('median_m'))} {f(r.get('p90_m'))} {f(r.get('worst_m'))} {f(r.get('floor_m'), 7)}  "
              f"{per:<32} {r.get('fallbacks', 0):>3} {r.get('safety_sequences', 0):>6}")  # fmt: skip
    rec = doc.get("recommended")
    if rec:
        print(
            f"\nrecommended: {rec['option']['key']} (median {rec['median_m']:.4f} m) → {out / rec['scenario_file']}"
        )
    print(
        f"plan: {out / 'plan.json'}, {out / 'plan.csv'}, {out / 'distributions.png'}, {out / 'paths.png'}"
    )


def main(args: argparse.Namespace) -> int:
    """Run `drilltwin plan` with parsed arguments; returns the exit code."""
    # the core and the executors only when planning (`drilltwin --help` stays light)
    from server.planner.cache import RunCache
    from server.planner.executors import make_executor
    from server.planner.planner import Planner

    try:
        settings = _settings(args)
        workers = None if args.workers is None else _int("--workers", args.workers)
        if workers is not None and workers < 1:
            raise PlanError("--workers: must be at least 1")
    except PlanError as exc:
        return _fail(str(exc))
    out = Path(args.out) if args.out else Path("plans") / settings.base.name
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return _fail(f"--out {out}: cannot create the directory ({exc.strerror})")
    try:
        executor = make_executor(workers, args.ray)
    except PlanError as exc:
        return _fail(str(exc))
    cache = RunCache(args.cache) if args.cache else None
    print(
        f"drilltwin: planning {len(settings.options)} options × {len(settings.screen_seeds)} "
        f"screen seeds, top {settings.top_k} × {len(settings.seeds)} seeds on "
        f"{executor.name} ({executor.workers} workers) …",
        file=sys.stderr,
    )
    show, bar = _progress_bar(args.quiet)
    planner = Planner(settings, executor, out, cache=cache, progress=show)
    try:
        doc = planner.run()
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        print(
            f"drilltwin: interrupted; the partial plan is in {out / 'plan.json'}", file=sys.stderr
        )
        return EXIT_INTERRUPTED
    finally:
        executor.close()
    if bar is not None:
        bar.close()
    print_ranking(doc, out)
    return 0
