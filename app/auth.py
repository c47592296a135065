"""Bearer-token authentication for writes: uploads, deletes, SPARQL Update, Graph Store writes.

With no token configured (``--no-token``), writes are open only to a local, single-user server's own
pages and tools: the connection must come to and from a loopback address, the ``Host`` must name a
loopback host (a DNS-rebound name does not), and a browser's ``Origin`` / ``Sec-Fetch-Site`` must say
the request comes from this server's own origin (a cross-site form POST does not). Tokens are
compared with ``hmac.compare_digest`` so the time taken does not reveal how much of a guess was right.
"""

from __future__ import annotations

import hmac
import os
import secrets
from urllib.parse import urlsplit

from fastapi import HTTPException, Request

from app.deps import SettingsDep
from ontology.settings import DataDir, Settings


def generate_token() -> str:
    """A fresh random token (32 url-safe bytes of entropy)."""
    return secrets.token_urlsafe(32)


def stored_token(data_dir: str | None) -> tuple[str, bool]:
    """(token, generated now) for a data directory: kept in ``<data>/token`` (mode 0600) so clients
    keep working across restarts; a fresh one when there is no data directory."""
    if not data_dir:
        return generate_token(), True
    path = DataDir(data_dir).token
    try:
        with open(path) as f:
            token = f.read().strip()
        if token:
            return token, False
    except FileNotFoundError:
        pass
    token = generate_token()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(token + "\n")
    return token, True


LOOPBACK_HOSTS = frozenset({"127.0.0.1", "::1", "localhost"})


def is_loopback(host: str | None) -> bool:
    """Whether ``host`` (an address or name, IPv6 with or without brackets) is this machine's loopback."""
    return bool(host) and (host.strip("[]").lower() in LOOPBACK_HOSTS or host.startswith("127."))  # type: ignore[union-attr]


def _host_of(netloc: str) -> str:
    return urlsplit(f"//{netloc}").hostname or ""


def open_write_refusal(request: Request) -> str | None:
    """Why a write without a token is refused (None: it comes from this machine's own origin)."""
    server, client = request.scope.get("server"), request.client
    if not (server and is_loopback(server[0]) and client and is_loopback(client.host)):
        return "writes without a token are only taken on and from a loopback address: start the server with a token"
    host = request.headers.get("host", "")
    if not is_loopback(_host_of(host)):
        return f"Host {host!r} is not a loopback name (DNS rebinding?): a write without a token must name http://127.0.0.1:<port>/"
    origin = request.headers.get("origin")
    if origin is not None and (urlsplit(origin).netloc.lower() != host.lower()):
        return f"a write from the web page of {origin!r} (another origin) needs the token"
    if request.headers.get("sec-fetch-site", "same-origin") not in ("same-origin", "none"):
        return "a cross-site write needs the token"
    return None


def token_matches(expected: str, header: str | None) -> bool:
    """Whether an ``Authorization`` header carries ``Bearer <expected>``, compared in constant time."""
    if not header or not expected:  # an empty expected token matches nothing
        return False
    scheme, _, given = header.partition(" ")
    if scheme.lower() != "bearer":
        return False
    return hmac.compare_digest(given.strip().encode(), expected.encode())


async def require_token(request: Request, settings: SettingsDep) -> None:
    """FastAPI dependency: 401 unless the request carries the server's token (when it has one).
    ``async``: a plain dependency would cost a thread-pool hop per write request."""
    check_token(request, settings)


def check_token(request: Request, settings: Settings) -> None:
    """HTTPException 401 (403 for a refused open write) unless the request may write."""
    expected = settings.token
    if expected is None:
        refusal = open_write_refusal(request)
        if refusal is not None:
            raise HTTPException(status_code=403, detail=refusal)
        return
    if not token_matches(expected, request.headers.get("authorization")):
        raise HTTPException(
            status_code=401,
            detail="this operation writes: send `Authorization: Bearer <token>` with the server's token",
            headers={"WWW-Authenticate": 'Bearer realm="taskkb"'},
        )
