"""Request ids, structured JSON logs, Prometheus metrics and the request body limit, as one ASGI
middleware (pure ASGI: no per-request task or body copy, so the planner endpoints' floor stays low)."""

from __future__ import annotations

import json
import logging
import sys
import time
import uuid
from bisect import bisect_left
from collections import defaultdict
from collections.abc import Awaitable, Callable, MutableMapping
from typing import Any

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]

BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0)


class JsonFormatter(logging.Formatter):
    """One JSON object a line: time, level, logger, message, and the record's ``fields``."""

    def format(self, record: logging.LogRecord) -> str:
        """The record as one JSON line."""
        entry = {"ts": round(record.created, 3), "level": record.levelname.lower(), "logger": record.name,
                 "msg": record.getMessage()}
        entry.update(getattr(record, "fields", {}))
        if record.exc_info:
            entry["exc"] = self.formatException(record.exc_info)
        return json.dumps(entry, default=str)


def configure_logging(level: int = logging.INFO) -> None:
    """JSON lines on stderr for the ``taskkb`` loggers."""
    logger = logging.getLogger("taskkb")
    if not any(isinstance(h.formatter, JsonFormatter) for h in logger.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(JsonFormatter())
        logger.addHandler(handler)
    logger.setLevel(level)
    logger.propagate = False


class Metrics:
    """Counters and latency histograms by route template, rendered as Prometheus text."""

    def __init__(self) -> None:
        self.requests: dict[tuple[str, str, int], int] = defaultdict(int)
        self.buckets: dict[str, list[int]] = defaultdict(lambda: [0] * (len(BUCKETS) + 1))
        self.sums: dict[str, float] = defaultdict(float)

    def observe(self, method: str, route: str, status: int, seconds: float) -> None:
        """Count one request and its latency under its route template."""
        self.requests[(method, route, status)] += 1
        self.buckets[route][bisect_left(BUCKETS, seconds)] += 1
        self.sums[route] += seconds

    def render(self, gauges: dict[str, tuple[str, dict[tuple[tuple[str, str], ...], float]]]) -> str:
        """Prometheus exposition text; ``gauges``: name -> (help, {labels: value})."""
        out = ["# HELP taskkb_http_requests_total HTTP requests by method, route and status.",
               "# TYPE taskkb_http_requests_total counter"]
        for (m, r, s), n in sorted(self.requests.items()):
            out.append(f'taskkb_http_requests_total{{method="{m}",route="{_esc(r)}",status="{s}"}} {n}')
        out += ["# HELP taskkb_http_request_duration_seconds Request latency by route.",
                "# TYPE taskkb_http_request_duration_seconds histogram"]
        for route, counts in sorted(self.buckets.items()):
            acc = 0
            for le, c in zip((*BUCKETS, float("inf")), counts, strict=True):
                acc += c
                le_s = "+Inf" if le == float("inf") else repr(le)
                out.append(f'taskkb_http_request_duration_seconds_bucket{{route="{_esc(route)}",le="{le_s}"}} {acc}')
            out.append(f'taskkb_http_request_duration_seconds_sum{{route="{_esc(route)}"}} {self.sums[route]:.6f}')
            out.append(f'taskkb_http_request_duration_seconds_count{{route="{_esc(route)}"}} {acc}')
        for name, (help_text, series) in gauges.items():
            out += [f"# HELP {name} {help_text}", f"# TYPE {name} gauge"]
            for labels, value in sorted(series.items()):
                lab = ",".join(f'{k}="{_esc(v)}"' for k, v in labels)
                out.append(f"{name}{{{lab}}} {value}" if lab else f"{name} {value}")
        return "\n".join(out) + "\n"


def _esc(s: str) -> str:
    return s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")


class _TooLarge(Exception):
    pass


class ObservabilityMiddleware:
    """Assigns ``X-Request-ID`` (or echoes the client's), enforces ``max_body`` bytes (413), records
    metrics and writes one JSON log line per request."""

    def __init__(self, app: ASGIApp, metrics: Metrics, max_body: int, log_requests: bool = True):
        self.app = app
        self.metrics = metrics
        self.max_body = max_body
        self.log = logging.getLogger("taskkb.http") if log_requests else None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()
        headers = dict(scope.get("headers") or ())
        given = headers.get(b"x-request-id", b"").decode("latin-1")
        rid = given if 0 < len(given) <= 64 and given.isprintable() else uuid.uuid4().hex[:16]
        scope.setdefault("state", {})["request_id"] = rid
        status = 500
        started = False

        async def send_wrapped(message: Message) -> None:
            nonlocal status, started
            if message["type"] == "http.response.start":
                started = True
                status = message["status"]
                message["headers"] = [*message.get("headers", []), (b"x-request-id", rid.encode())]
            await send(message)

        try:
            length = int(headers.get(b"content-length", b"0") or 0)
        except ValueError:
            length = 0
        if length > self.max_body:
            await self._too_large(send_wrapped, rid)
        else:
            seen = 0

            async def receive_limited() -> Message:
                nonlocal seen
                message = await receive()
                if message["type"] == "http.request":
                    seen += len(message.get("body", b""))
                    if seen > self.max_body:
                        raise _TooLarge
                return message

            try:
                await self.app(scope, receive_limited, send_wrapped)
            except _TooLarge:
                if started:
                    raise
                await self._too_large(send_wrapped, rid)
        route = scope.get("route")
        template = getattr(route, "path", None) or "unmatched"
        elapsed = time.perf_counter() - start
        self.metrics.observe(scope["method"], template, status, elapsed)
        if self.log is not None:
            self.log.info("request", extra={"fields": {
                "request_id": rid, "method": scope["method"], "path": scope["path"], "route": template,
                "status": status, "ms": round(elapsed * 1000, 3)}})

    async def _too_large(self, send: Send, rid: str) -> None:
        body = json.dumps({"error": f"the request body exceeds the limit of {self.max_body} bytes",
                           "status": 413, "request_id": rid}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})
