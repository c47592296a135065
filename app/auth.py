"""Bearer-token authentication for writes: uploads, deletes, SPARQL Update, Graph Store writes.

With no token configured, writes are open (a local, single-user server). Tokens are compared with
``hmac.compare_digest`` so the time taken does not reveal how much of a guess was right.
"""

from __future__ import annotations

import hmac
import os
import secrets

from fastapi import HTTPException, Request

from app.deps import SettingsDep
from ontology.settings import DataDir


def generate_token() -> str:
    """A fresh random token (32 url-safe bytes of entropy)."""
    return secrets.token_urlsafe(32)


def stored_token(data_dir: str | None) -> str:
    """The token generated for a data directory, kept in ``<data>/token`` (mode 0600) so clients keep
    working across restarts; a fresh one when there is no data directory."""
    if not data_dir:
        return generate_token()
    path = DataDir(data_dir).token
    try:
        with open(path) as f:
            token = f.read().strip()
        if token:
            return token
    except FileNotFoundError:
        pass
    token = generate_token()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(token + "\n")
    return token


def token_matches(expected: str, header: str | None) -> bool:
    """Whether an ``Authorization`` header carries ``Bearer <expected>``, compared in constant time."""
    if not header:
        return False
    scheme, _, given = header.partition(" ")
    if scheme.lower() != "bearer":
        return False
    return hmac.compare_digest(given.strip().encode(), expected.encode())


def require_token(request: Request, settings: SettingsDep) -> None:
    """FastAPI dependency: 401 unless the request carries the server's token (when it has one)."""
    expected = settings.token
    if expected is None:
        return
    if not token_matches(expected, request.headers.get("authorization")):
        raise HTTPException(
            status_code=401,
            detail="this operation writes: send `Authorization: Bearer <token>` with the server's token",
            headers={"WWW-Authenticate": 'Bearer realm="taskkb"'},
        )
