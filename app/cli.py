"""`hilare serve [--host H] [--port P] [--data-dir DIR]`: the web app and REST API on uvicorn.

The core's `hilare` command finds `register` through the entry point group
``hilare.subcommands`` (pyproject.toml), so the app adds `serve` without the core knowing it.

Options override the environment (``HILARE_HOST``, ``HILARE_PORT``, ``HILARE_DATA_DIR``, ...),
which overrides the defaults (127.0.0.1, 8000, ./hilare-data). The port is bound before the
app starts, so a busy port fails at once (exit 2, one line). Ctrl-C or SIGTERM stops the server
cleanly: requests finish, runs left are marked interrupted, worker threads are joined.
With ``HILARE_DASK_SCHEDULER`` set, a scheduler that cannot be reached fails start-up the
same way, and so does a damaged database (one line naming the file).

Listening on anything but loopback needs a token (``--token`` / ``HILARE_TOKEN``; exit 2
without one); with a token the server prints a login URL that sets a session cookie in the
browser, and scripts send ``Authorization: Bearer <token>`` (README, "Running it on a network").
"""

from __future__ import annotations

import argparse
import errno
import os
import signal
import socket
from pathlib import Path
from urllib.parse import quote

from pydantic import ValidationError

from app.errors import StorageUnavailable
from app.security import is_loopback
from app.settings import Settings
from app.storage import check_database
from hilare_core.errors import InputError


def register(subparsers) -> None:
    """Add `serve` to the `hilare` subcommands."""
    parser = subparsers.add_parser("serve", help="run the web app and REST API")
    parser.add_argument("--host", help="address to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, help="port to listen on (default 8000)")
    parser.add_argument(
        "--data-dir", metavar="DIR", help="runs database and logs (default ./hilare-data)"
    )
    parser.add_argument("--token", help="required of every request (needed to listen off loopback)")
    parser.add_argument(
        "--allowed-origin",
        action="append",
        metavar="ORIGIN",
        help="another origin (scheme://host:port) whose pages may use the API (repeatable)",
    )
    parser.add_argument(
        "--allowed-host",
        action="append",
        metavar="NAME",
        help="another name of this machine browsers may use in the URL (repeatable)",
    )
    parser.set_defaults(handler=serve)


def load_settings(args: argparse.Namespace) -> Settings:
    """Settings from the options given, then the environment; bad values raise InputError."""
    options = {
        "host": args.host,
        "port": args.port,
        "data_dir": args.data_dir,
        "token": args.token,
        "allowed_origins": args.allowed_origin,
        "allowed_hosts": args.allowed_host,
    }
    given = {name: value for name, value in options.items() if value is not None}
    try:
        return Settings(**given)
    except ValidationError as exc:
        error = exc.errors()[0]
        name = str(error["loc"][0]) if error["loc"] else "settings"
        option = {"allowed_origins": "allowed-origin", "allowed_hosts": "allowed-host"}.get(name)
        option = option or name.replace("_", "-")
        where = f"--{option}" if name in given else f"HILARE_{name.upper()}"
        raise InputError(where, error["msg"]) from None


def check_access(settings: Settings) -> None:
    """InputError when the server would listen off loopback without a token."""
    if not is_loopback(settings.host) and not settings.token:
        raise InputError(
            "--token",
            f"required to listen on {settings.host}, which other machines can reach "
            "(or set HILARE_TOKEN, or listen on 127.0.0.1)",
        )


def check_data_dir(path: Path) -> None:
    """Create the data dir, or InputError if it cannot be created or written or its database
    is damaged (one line naming the file and what to do)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError("--data-dir", f"cannot create {path} ({exc.strerror})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise InputError("--data-dir", f"{path} is not writable")
    try:
        check_database(path)
    except StorageUnavailable as exc:
        raise InputError("--data-dir", str(exc)) from None


def bind(host: str, port: int) -> socket.socket:
    """A listening TCP socket on host:port, or InputError (port in use, bad address)."""
    try:
        family, kind, proto, _, address = socket.getaddrinfo(
            host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
        )[0]
    except socket.gaierror as exc:
        raise InputError("--host", f"cannot resolve {host!r} ({exc.strerror})") from None
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(address)
        sock.listen(2048)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise InputError("--port", f"{host}:{port} is already in use") from None
        raise InputError("--host", f"cannot listen on {host}:{port} ({exc.strerror})") from None
    return sock


def url_of(host: str, port: int) -> str:
    return f"http://[{host}]:{port}/" if ":" in host else f"http://{host}:{port}/"


def _interrupt(signum: int, frame) -> None:
    raise KeyboardInterrupt


def serve(args: argparse.Namespace) -> int:
    """Serve until Ctrl-C or SIGTERM; 0 on a clean stop."""
    # Imported here, so that the other subcommands do not load the web stack.
    import uvicorn

    from app.cluster import open_executor
    from app.main import create_app

    settings = load_settings(args)
    check_access(settings)
    check_data_dir(settings.data_dir)
    sock = bind(settings.host, settings.port)
    try:
        executor = open_executor(settings)  # the app owns it from here and closes it
    except InputError:
        sock.close()
        raise
    server = uvicorn.Server(
        uvicorn.Config(create_app(settings, executor), log_level="warning", access_log=False)
    )
    # uvicorn handles SIGINT/SIGTERM while serving and re-raises the signal once it has shut
    # down; this handler turns that SIGTERM into the same quiet exit as Ctrl-C. (If the app
    # fails to start, uvicorn logs why and exits with status 3.)
    previous = signal.signal(signal.SIGTERM, _interrupt)
    url = url_of(settings.host, settings.port)
    if not is_loopback(settings.host):
        print(
            f"warning: listening on {settings.host}: reachable from other machines; "
            "anyone with the token can drive it",
            flush=True,
        )
    print(f"Hilare is running at {url} (API docs at {url}docs; Ctrl-C to stop)", flush=True)
    if settings.token:
        print(f"Log in from a browser at {url}login?token={quote(settings.token)}", flush=True)
    try:
        server.run(sockets=[sock])
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        sock.close()
    return 0
