"""Who may open a dashboard session: the Origin and Host checks of the websocket handshake.

Binding to 127.0.0.1 does not stop a web page in the user's own browser from opening
``ws://127.0.0.1:8080`` (websockets are not bound by the same-origin policy), nor a page whose
DNS name was rebound to 127.0.0.1. So every request is checked before viser sees it:

* **Host** (DNS rebinding): the name in the ``Host`` header must be one the server answers to:
  ``localhost``, any IP address literal (a rebinding attack needs a DNS name), the ``--host``
  name, this machine's name when serving on all interfaces (0.0.0.0 / ::), and the host of each
  ``--allow-origin``. Otherwise 403.
* **Origin** (cross-site websockets): a websocket upgrade that carries an ``Origin`` must come
  from the page's own origin (the Origin's host and port equal the ``Host`` header, scheme http or
  https) or from one of the ``--allow-origin`` values (a classroom server behind a proxy that
  serves it under another name). Otherwise 403. ``Origin: null`` (sandboxed frames, files) is
  refused.
* An upgrade **without** Origin is allowed: browsers always send one on a websocket handshake
  (a page cannot omit it), so only non-browser clients (scripts, the test suite's headless
  client) arrive without, and they could forge any header anyway.

viser 1.1 builds its websockets server inside a background thread with a fixed
``process_request`` and offers no hook, so :func:`guarded` puts a subclass of
``websockets.asyncio.server.serve`` in place only while a :class:`~ftsmc.app.dashboard.server.Dashboard`
constructs its ``ViserServer`` (the call that starts the server thread returns only once the
server is bound), then restores the original; tests check that the guard is in force.
"""

from __future__ import annotations

import contextlib
import inspect
import ipaddress
import socket
import threading
from typing import Any, Iterator, Sequence
from urllib.parse import urlsplit

__all__ = ["OriginPolicy", "OriginError", "normalize_origin", "guarded"]

_DEFAULT_PORT = {"http": 80, "https": 443}


class OriginError(ValueError):
    """An ``--allow-origin`` value that is not ``scheme://host[:port]``."""


def normalize_origin(value: str) -> str:
    """``scheme://host[:port]`` in lower case, the scheme's default port dropped (as browsers send it)."""
    try:
        parts = urlsplit(value.strip())
        port = parts.port
    except ValueError:
        raise OriginError(f"--allow-origin: {value!r}; expected scheme://host[:port]") from None
    if parts.scheme not in _DEFAULT_PORT or not parts.hostname or parts.path not in ("", "/") \
            or parts.query or parts.fragment or parts.username or parts.password:
        raise OriginError(f"--allow-origin: {value!r}; expected http(s)://host[:port], without a path")
    host = parts.hostname.lower()
    if ":" in host:
        host = f"[{host}]"
    shown_port = "" if port in (None, _DEFAULT_PORT[parts.scheme]) else f":{port}"
    return f"{parts.scheme}://{host}{shown_port}"


def _split_host(value: str) -> tuple[str, int | None] | None:
    """The host name and port of a ``Host`` header; None when it does not parse."""
    try:
        parts = urlsplit(f"//{value.strip()}")
        return (parts.hostname or "").lower(), parts.port
    except ValueError:
        return None


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name.strip("[]"))
        return True
    except ValueError:
        return False


class OriginPolicy:
    """The Host and Origin rules above, for a server bound to ``host``."""

    def __init__(self, host: str, allow_origins: Sequence[str] = ()) -> None:
        self.allow_origins = frozenset(normalize_origin(o) for o in allow_origins)
        names = {"localhost"}
        bind = host.strip("[]").lower()
        if bind and not _is_ip(bind):
            names.add(bind)
        if bind in ("", "0.0.0.0", "::"):
            for name in (socket.gethostname(), socket.getfqdn()):
                if name:
                    names.add(name.lower())
        names.update(urlsplit(o).hostname or "" for o in self.allow_origins)
        self.names = frozenset(n for n in names if n)

    def host_allowed(self, host_header: str | None) -> bool:
        parsed = _split_host(host_header or "")
        if parsed is None or not parsed[0]:
            return False
        name = parsed[0]
        return _is_ip(name) or name in self.names or name.endswith(".localhost")

    def refusal(self, headers: Any) -> str | None:
        """Why a request with these headers is refused, or None when it may go on."""
        host = headers.get("Host")
        if not self.host_allowed(host):
            return "forbidden: this server does not answer to that Host name"
        if (headers.get("Upgrade") or "").lower() != "websocket":
            return None
        origin = headers.get("Origin")
        if origin is None:
            return None  # not a browser (see the module docstring)
        try:
            normalized = normalize_origin(origin)
        except OriginError:
            return "forbidden: websocket from an unknown origin"
        if normalized in self.allow_origins:
            return None
        o = urlsplit(normalized)
        h = _split_host(host)
        assert h is not None  # host_allowed parsed it
        own_port = h[1] if h[1] is not None else _DEFAULT_PORT[o.scheme]
        if (o.hostname or "") == h[0].strip("[]") and (o.port or _DEFAULT_PORT[o.scheme]) == own_port:
            return None
        return "forbidden: websocket from another origin (see ftsmc serve --allow-origin)"


_HOOK_LOCK = threading.Lock()


@contextlib.contextmanager
def guarded(policy: OriginPolicy) -> Iterator[None]:
    """Every websockets server created inside this block checks ``policy`` before its own
    ``process_request`` (viser's HTTP file server) runs."""
    import websockets.asyncio.server as wss

    with _HOOK_LOCK:
        original = wss.serve

        class GuardedServe(original):  # type: ignore[misc, valid-type]
            def __init__(self, *args: Any, process_request: Any = None, **kwargs: Any) -> None:
                inner = process_request

                async def process(connection: Any, request: Any) -> Any:
                    why = policy.refusal(request.headers)
                    if why is not None:
                        return connection.respond(403, why + "\n")
                    if inner is None:
                        return None
                    result = inner(connection, request)
                    return await result if inspect.isawaitable(result) else result

                super().__init__(*args, process_request=process, **kwargs)

        GuardedServe.policy = policy  # type: ignore[attr-defined]
        wss.serve = GuardedServe
        try:
            yield
        finally:
            wss.serve = original
