"""``ftsmc serve``: the browser dashboard, after the address and origins are checked."""

from __future__ import annotations

import argparse
from typing import Any, TextIO

from ftsmc.core.model import Scenario
from ftsmc.core.presets import preset_names
from ftsmc.core.scenario import ScenarioError, load_scenario

from .common import UsageError, add_plugin_arg


def _check_listen(host: str, port: int) -> None:
    """Refuse, in one line, a --host that does not resolve or a port this machine cannot listen on.

    viser binds in a thread of its own, where a failure prints a traceback and the command hangs.
    """
    import socket

    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError) as exc:
        raise UsageError(f"--host: {host!r} does not resolve to an address of this machine ({exc})") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError as exc:
            raise UsageError(f"--host {host} --port {port}: cannot listen there ({exc.strerror or exc}); "
                             "expected a free port on an address of this machine") from None


def cmd_serve(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    first: str | Scenario | None = args.preset
    if args.preset is not None and args.preset not in preset_names():
        if not args.preset.endswith(".json"):
            raise ScenarioError(f"--preset: {args.preset!r} is not a preset; expected one of "
                                f"{', '.join(preset_names())}, or a preset file (.json)")
        first = load_scenario(args.preset)  # after the plug-ins: a file may name a plug-in's plant
    if not 0 < args.port < 65536:
        raise UsageError(f"--port: {args.port}; expected 1-65535")
    _check_listen(args.host, args.port)
    from ..origin import OriginError, normalize_origin

    try:
        origins = [normalize_origin(o) for o in args.allow_origin]
    except OriginError as exc:
        raise UsageError(str(exc)) from None
    try:
        from ftsmc.app.dashboard import (
            serve,  # lazy: viser is heavy and only this command needs it
        )
    except ImportError as exc:
        err.write(f"ftsmc: the dashboard cannot be loaded ({exc})\n")
        return 1
    serve(args.host, args.port, first, allow_origins=origins)
    return 0


def add_parsers(sub: Any) -> None:
    """Register ``serve`` with their handlers."""
    q = sub.add_parser("serve", help="start the browser dashboard")
    q.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    q.add_argument("--port", type=int, default=8080, help="port (default 8080)")
    q.add_argument("--preset", metavar="PRESET|FILE.json", help="preset (or preset file) to open first")
    add_plugin_arg(q)
    q.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                   help="also accept websockets from pages of this origin, e.g. https://lab.example.org "
                        "(a server behind a proxy): http(s)://host[:port], each named in full (no wildcards); repeatable. "
                        "By default only the page's own origin, "
                        "and Host names this server answers to (localhost, IP addresses, --host)")
    q.set_defaults(func=cmd_serve)
