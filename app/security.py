"""Who may talk to the app, and how much: pure ASGI middleware in front of every route.

In order, outermost first (`install_security`):
- `HostCheck`: the Host header must be a loopback name, the configured host or one of
  `allowed_hosts` (defeats DNS rebinding) -> 400.
- `TokenCheck`: with a token configured, every request and websocket carries it, as
  ``Authorization: Bearer <token>`` or as the session cookie that ``GET /login?token=<token>``
  sets (HttpOnly, SameSite=Strict) before redirecting to ``/`` -> 401.
- `OriginCheck`: websockets and state-changing requests (POST, PUT, PATCH, DELETE) coming
  from a browser page must come from the app's own origin or one of `allowed_origins`
  (defeats cross-site requests and websocket hijacking); requests without ``Origin`` (scripts,
  curl) pass -> 403.
- `BodyLimit`: a request body longer than `max_body_bytes` is refused before it is parsed,
  from its Content-Length or while it streams in -> 413.

HTTP refusals are JSON ``{"detail": "..."}``; a refused websocket is closed before it is
accepted with code 1008 (policy violation), which servers answer with HTTP 403.
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import socket
from urllib.parse import urlsplit

from starlette.datastructures import Headers, QueryParams
from starlette.exceptions import HTTPException
from starlette.responses import JSONResponse, RedirectResponse
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.settings import Settings

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
WILDCARD_HOSTS = frozenset({"", "0.0.0.0", "::"})
UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
COOKIE_NAME = "hilare_session"
LOGIN_PATH = "/login"
POLICY_VIOLATION = 1008


def is_loopback(host: str) -> bool:
    """Whether `host` (a name or an address) only ever means this machine."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _host_name(netloc: str) -> str:
    """``"[::1]:8000"`` -> ``"::1"``, ``"Example.org.:80"`` -> ``"example.org"``."""
    try:
        name = urlsplit(f"//{netloc}").hostname or ""
    except ValueError:
        return ""
    return name.rstrip(".")


def _is_ip_literal(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


async def refuse(scope: Scope, receive: Receive, send: Send, status: int, detail: str) -> None:
    """Answer `status` with a JSON detail, or close a websocket before accepting it."""
    if scope["type"] == "websocket":
        await send({"type": "websocket.close", "code": POLICY_VIOLATION, "reason": detail[:120]})
        return
    headers = {"WWW-Authenticate": "Bearer"} if status == 401 else None
    await JSONResponse({"detail": detail}, status_code=status, headers=headers)(
        scope, receive, send
    )


class HostCheck:
    """400 unless the Host header names this server (see the module docstring)."""

    def __init__(self, app: ASGIApp, settings: Settings) -> None:
        self.app = app
        extra = (name.lower() for name in settings.allowed_hosts)
        names = {*LOOPBACK_NAMES, settings.host.lower(), *extra}
        # Bound to every interface, the server is reached by whatever address or name the
        # network gives this machine; the token (required then) guards it, IP literals and the
        # machine's own names are accepted, other names (rebinding domains) still are not.
        self.any_address = settings.host in WILDCARD_HOSTS
        if self.any_address:
            names |= {socket.gethostname().lower(), socket.getfqdn().lower()}
        self.names = frozenset(names)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        host = Headers(scope=scope).get("host", "")
        name = _host_name(host).lower()
        if name in self.names or (self.any_address and _is_ip_literal(name)):
            return await self.app(scope, receive, send)
        shown = host[:60] or "(none)"
        await refuse(scope, receive, send, 400, f"Host: {shown} is not a name of this server")


def session_value(token: str) -> str:
    """The session cookie's value: derived from the token, so the cookie does not hold it."""
    return hmac.new(token.encode(), b"hilare-session", hashlib.sha256).hexdigest()


class TokenCheck:
    """401 unless the request carries the token or the session cookie; serves /login."""

    def __init__(self, app: ASGIApp, token: str) -> None:
        self.app = app
        self.token = token
        self.session = session_value(token)

    def _carries_token(self, headers: Headers) -> bool:
        scheme, _, credentials = headers.get("authorization", "").partition(" ")
        if scheme.lower() == "bearer" and hmac.compare_digest(
            credentials.strip().encode(), self.token.encode()
        ):
            return True
        cookies = headers.get("cookie", "")
        for pair in cookies.split(";"):
            name, _, value = pair.strip().partition("=")
            if name == COOKIE_NAME and hmac.compare_digest(value.encode(), self.session.encode()):
                return True
        return False

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        if scope["type"] == "http" and scope["path"] == LOGIN_PATH:
            return await self._login(scope, receive, send)
        if self._carries_token(Headers(scope=scope)):
            return await self.app(scope, receive, send)
        detail = "a token is required: open the login URL printed at start-up or send "
        await refuse(scope, receive, send, 401, detail + "Authorization: Bearer <token>")

    async def _login(self, scope: Scope, receive: Receive, send: Send) -> None:
        given = QueryParams(scope.get("query_string", b"")).get("token", "")
        if scope["method"] != "GET" or not hmac.compare_digest(given.encode(), self.token.encode()):
            return await refuse(scope, receive, send, 401, "token: wrong or missing")
        response = RedirectResponse("/", status_code=303)
        response.set_cookie(
            COOKIE_NAME,
            self.session,
            httponly=True,
            samesite="strict",
            secure=scope.get("scheme") == "https",
        )
        await response(scope, receive, send)


class OriginCheck:
    """403 for websockets and state-changing requests sent by a page of another origin."""

    def __init__(self, app: ASGIApp, allowed_origins: list[str]) -> None:
        self.app = app
        self.allowed = frozenset(o.rstrip("/").lower() for o in allowed_origins)

    def _allowed(self, headers: Headers) -> bool:
        origin = headers.get("origin")
        if origin is None:
            # Browsers send Origin with every cross-origin request they make; without it,
            # Sec-Fetch-Site (when present) still tells a cross-site request apart.
            return headers.get("sec-fetch-site", "same-origin") != "cross-site"
        origin = origin.rstrip("/").lower()
        if origin in self.allowed:
            return True
        netloc = urlsplit(origin).netloc if "://" in origin else ""
        return bool(netloc) and netloc == headers.get("host", "").lower()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        checked = scope["type"] == "websocket" or (
            scope["type"] == "http" and scope["method"] in UNSAFE_METHODS
        )
        if not checked:
            return await self.app(scope, receive, send)
        headers = Headers(scope=scope)
        if self._allowed(headers):
            return await self.app(scope, receive, send)
        origin = headers.get("origin", "(cross-site)")[:60]
        detail = f"Origin: {origin} may not change this server's state (see --allowed-origin)"
        await refuse(scope, receive, send, 403, detail)


class BodyTooLarge(HTTPException):
    """The request body is longer than the server accepts (413)."""

    def __init__(self, limit: int) -> None:
        super().__init__(
            413,
            f"body: longer than this server's limit of {limit} bytes (HILARE_MAX_BODY_BYTES)",
        )


class BodyLimit:
    """413 for a body over `max_bytes`: from Content-Length before reading, or on the chunk
    that passes the limit (the error is raised from `receive`, before anything parses it)."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        declared = Headers(scope=scope).get("content-length", "")
        if declared.isdigit() and int(declared) > self.max_bytes:
            return await refuse(scope, receive, send, 413, BodyTooLarge(self.max_bytes).detail)
        received = 0
        started = False

        async def counting_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise BodyTooLarge(self.max_bytes)
            return message

        async def watching_send(message: Message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, counting_receive, watching_send)
        except BodyTooLarge as exc:
            if started:
                raise
            await refuse(scope, receive, send, 413, exc.detail)


def install_security(app, settings: Settings) -> None:
    """Add the middleware above to `app` (a Starlette/FastAPI app), Host check outermost."""
    app.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(OriginCheck, allowed_origins=settings.allowed_origins)
    if settings.token:
        app.add_middleware(TokenCheck, token=settings.token)
    app.add_middleware(HostCheck, settings=settings)
