"""Command-line options shared by the commands that serve the live service (`serve`, `replay`)."""

from __future__ import annotations

import argparse


def add_listen_options(p: argparse.ArgumentParser) -> None:
    """--host, --port and --viser-port of a command that serves the live service."""
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1: this machine only; 0.0.0.0: every "
        "interface, and then actions need the control token)",
    )
    p.add_argument(
        "--port",
        type=int,
        default=8000,
        help="port of the REST API, the docs and the rig-floor page (default 8000)",
    )
    p.add_argument(
        "--viser-port",
        type=int,
        default=8080,
        help="port of the 3-D view (default 8080; the next free one if busy)",
    )
