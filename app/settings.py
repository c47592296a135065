"""Server settings: one pydantic model, filled from CLI flags and ``TASKKB_*`` environment variables."""

from __future__ import annotations

import os

from pydantic import BaseModel, Field


def _env_float(name: str, default: float) -> float:
    raw = os.environ.get(name)
    return float(raw) if raw else default


def _env_int(name: str, default: int) -> int:
    raw = os.environ.get(name)
    return int(raw) if raw else default


class Settings(BaseModel):
    """What ``create_app`` needs; every field has a safe default for tests."""

    data_dir: str | None = Field(None, description="persistent data directory (store, arrays, jobs)")
    store: str | None = Field(None, description="`memory`, a directory, or a SPARQL endpoint URL")
    token: str | None = Field(None, description="bearer token required for writes; None = writes open")
    load_bundled: bool = Field(False, description="ingest the bundled LACK demonstrations into an empty store")
    sparql_timeout: float = Field(10.0, gt=0, description="seconds before a /sparql query answers 503")
    sparql_max_rows: int = Field(100_000, gt=0, description="result rows (or triples) before 413")
    sparql_workers: int = Field(2, ge=1, description="researcher queries evaluated at once; more wait, then 503")
    max_body_bytes: int = Field(200 * 1024 * 1024, gt=0, description="request bodies above this answer 413")
    cors_origins: list[str] = Field(default_factory=list, description="allowed CORS origins; empty = no CORS")
    worker_processes: int = Field(1, ge=0, description="ingest parser processes; 0 = parse in the writer thread")
    log_requests: bool = Field(True, description="one JSON log line per request")

    @classmethod
    def from_env(cls, **overrides: object) -> Settings:
        """Defaults <- environment <- explicit overrides (those not None)."""
        values: dict[str, object] = {
            "data_dir": os.environ.get("TASKKB_DATA") or None,
            "store": os.environ.get("TASKKB_STORE") or None,
            "token": os.environ.get("TASKKB_TOKEN") or None,
            "sparql_timeout": _env_float("TASKKB_SPARQL_TIMEOUT", 10.0),
            "sparql_max_rows": _env_int("TASKKB_SPARQL_MAX_ROWS", 100_000),
            "sparql_workers": _env_int("TASKKB_SPARQL_WORKERS", 2),
            "max_body_bytes": _env_int("TASKKB_MAX_BODY_BYTES", 200 * 1024 * 1024),
            "cors_origins": [o for o in os.environ.get("TASKKB_CORS_ORIGINS", "").split(",") if o],
            "worker_processes": _env_int("TASKKB_WORKERS", 1),
        }
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)
