"""Every setting of taskkb in one place: one pydantic-settings class, and the data-directory layout.

Precedence, highest first: explicit values (CLI flags, ``create_app(Settings(...))``), ``TASKKB_*``
environment variables, the defaults below. It lives in the lowest layer so that every step reads
the same class: the vocabulary (``TASKKB_BASE``), the remote store (``TASKKB_STORE_*``), the server
and the CLI.
"""

from __future__ import annotations

import errno
import os
import tempfile
from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import AliasChoices, Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

# What one upload may hold (``ingest.input_limits`` checks them): the numbers live in ``ontology.limits``
from ontology.limits import (
    DEFAULT_MAX_DEPTH,
    DEFAULT_MAX_FRAMES,
    DEFAULT_MAX_HANDS,
    DEFAULT_MAX_INFLATED,
    DEFAULT_MAX_OBJECTS,
    DEFAULT_MAX_SEGMENTS,
)

DEFAULT_BASE = "https://taskkb.org/data/"
DEFAULT_MAX_BODY = 200 * 1024 * 1024


class VocabularySettings(BaseSettings):
    """The part of :class:`Settings` the vocabulary reads when it is imported (``TASKKB_BASE``).

    On its own so that importing ``ontology.vocab`` never fails on another variable's bad value: that
    is reported where the process reads its :class:`Settings` (``taskkb serve``: exit code 2).
    """

    # populate_by_name: code passes field names (data_dir=...), the environment the aliases only; an
    # empty variable counts as unset (TASKKB_TOKEN= is no token, as before).
    model_config = SettingsConfigDict(env_prefix="TASKKB_", extra="ignore", validate_assignment=True,
                                      populate_by_name=True, env_ignore_empty=True)

    base: str = Field(DEFAULT_BASE, description="IRI base of this deployment's individuals and graphs")


class Settings(VocabularySettings):
    """What a taskkb process needs; every field has a safe default for tests and local use."""

    data_dir: str | None = Field(None, validation_alias="TASKKB_DATA",
                                 description="persistent data directory (store, arrays, jobs, token)")
    store: str | None = Field(None, description="`memory`, a store directory, or a SPARQL endpoint URL")
    store_update: str | None = Field(None, description="a remote store's Update URL, when not derived from `store`")
    store_gsp: str | None = Field(None, description="a remote store's Graph Store URL; `none` = through SPARQL")
    store_timeout: float = Field(60.0, gt=0, description="seconds per request to a remote store")
    store_user: str | None = Field(None, description="a remote store's user for its update and Graph Store endpoints")
    store_password: str | None = Field(None, description="that user's password (HTTP Basic, or Digest for Virtuoso)")
    store_token: str | None = Field(None, description="a bearer token for a remote store's update and Graph Store endpoints")
    store_auth: Literal["basic", "digest", "bearer"] | None = Field(
        None, description="how to send the remote store's credentials; None = the profile's (Virtuoso: digest)")
    store_check: bool = Field(True, description="read the table files of the embedded on-disk store back against "
                              "their recorded checksums before opening it (start-up: new and changed files, a "
                              "rotating sample of the others, all of them after an unclean shutdown; "
                              "ontology/backends/table_sums.py); false = skip")
    store_check_sample_mb: float = Field(64.0, description="MiB of unchanged table files the start-up check reads "
                                         "back after a clean shutdown (the longest unread first: every file is read "
                                         "within store size / this many starts); 0 = none, negative = all")
    store_flush_mb: float = Field(8.0, ge=0, description="MiB of writes the embedded on-disk store holds in memory "
                                  "before it flushes them to disk (its memory grows about 3x this); 0 = never "
                                  "(RocksDB's own 128 MiB per index, up to gigabytes)")
    store_probe: bool = Field(True, description="check a remote store's endpoints at start-up (fail clearly if wrong)")
    queue_lease: float = Field(15.0, gt=0, description="seconds a worker's claim on a PostgreSQL-queued job lasts "
                               "without its heartbeat (how soon a killed worker's jobs are retried)")
    writer_cache_demos: int = Field(2000, ge=1, description="demonstrations whose parsed version the ingest writer "
                                    "keeps in memory (segments, occurrences, resampled paths; the least recently used are read from the "
                                    "store again when their task is recomputed; with a learner process, learner_process, it keeps "
                                    "them instead, for the writer_cache_tasks tasks it learned last)")
    writer_cache_tasks: int = Field(64, ge=1, description="tasks whose last-written graph, learning statistics and demo "
                                    "index the ingest writer keeps in memory (the others are read again or rewritten "
                                    "whole: same results)")
    serve_ingest: bool = Field(True, description="run the ingest writer inside `taskkb serve` "
                               "(off when `taskkb worker` processes do the ingest)")
    queue: str | None = Field(None, description="the job queue: None = SQLite under the data directory, "
                              "or `postgresql://...` shared by several hosts")
    recordings: str | None = Field(None, description="where the kept tracks/1 recordings are (POST /tasks/{task}/reparse):"
                                   " a directory every API process and worker reads, a shared volume across hosts; "
                                   "None = <data>/recordings")
    token: str | None = Field(None, description="bearer token required for writes; None = writes open")
    load_bundled: bool = Field(False, description="ingest the bundled LACK demonstrations into an empty store")
    sparql_timeout: float = Field(10.0, gt=0, description="seconds before a /sparql query answers 503")
    sparql_max_rows: int = Field(100_000, gt=0, description="result rows (or triples) before 413")
    sparql_workers: int = Field(2, ge=1, description="researcher queries evaluated at once; more wait, then 503")
    sparql_queue: int = Field(32, ge=0, description="researcher queries waiting for a worker before 503 busy")
    sparql_per_client: int = Field(0, ge=0, description="queries one client address may have running or waiting "
                                   "(0 = workers + half the queue)")
    sparql_memory_mb: int = Field(2048, ge=256, description="address-space limit (MiB) of a SPARQL worker process "
                                  "(every store): a query that needs more answers 503")
    sparql_update_timeout: float = Field(30.0, gt=0, description="seconds a SPARQL Update may take before 503")
    sparql_remote_allow: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="IRI prefixes SERVICE and LOAD may reach (comma-separated in the "
        "environment); empty = no remote SERVICE or LOAD (400)")
    max_body_bytes: int = Field(DEFAULT_MAX_BODY, gt=0, description="request bodies above this answer 413")
    max_frames: int = Field(DEFAULT_MAX_FRAMES, gt=0, description="frames one tracks/1 upload may hold (more: 422)")
    max_hands: int = Field(DEFAULT_MAX_HANDS, gt=0, description="hands one upload may hold (more: 422)")
    max_objects: int = Field(DEFAULT_MAX_OBJECTS, gt=0, description="objects one upload may hold (more: 422)")
    max_segments: int = Field(DEFAULT_MAX_SEGMENTS, gt=0, description="segments one segments/1 upload may hold "
                              "(more: 422)")
    max_inflated_bytes: int = Field(DEFAULT_MAX_INFLATED, gt=0, description="bytes an .npz upload's arrays may "
                                    "inflate to (read from its zip directory before any is inflated; more: 422)")
    max_json_depth: int = Field(DEFAULT_MAX_DEPTH, ge=5, le=512, description="JSON nesting depth of an upload "
                                "(checked before decoding; deeper: 422)")
    cors_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="allowed CORS origins (comma-separated in the environment); empty = no CORS")
    worker_processes: int = Field(1, ge=0, validation_alias=AliasChoices("TASKKB_PARSERS", "TASKKB_WORKERS"),
                                  description="ingest parser processes; 0 = parse in the writer thread "
                                  "(TASKKB_PARSERS; TASKKB_WORKERS is its former, deprecated name)")
    serve_workers: int = Field(1, ge=1, description="API processes of `taskkb serve` on its one port "
                               "(more than one needs a remote store: the embedded one opens in one process)")
    log_requests: bool = Field(True, description="one JSON log line per request")
    switch_interval_ms: float = Field(0.5, gt=0, le=100, description="how long a thread of the web process may "
                                      "hold the interpreter while another waits for it (sys.setswitchinterval): "
                                      "a short one lets lookups through while the ingest writer thread computes "
                                      "(Python's default is 5)")
    sparql_nice: int = Field(10, ge=0, le=19, description="scheduling niceness of the /sparql worker processes "
                             "(Linux): planner lookups go first when a researcher query and they compete for "
                             "the processor; 0 = the server's own")
    writer_nice: int = Field(10, ge=0, le=19, description="scheduling niceness of the ingest writer thread, the parser "
                             "processes and the embedded store's flush and compaction threads (Linux): when they "
                             "and the requests compete for the processor, the requests go first; 0 = the process's own")
    learner_process: bool = Field(True, description="learn each task in a process of its own (taskkb-learner) "
                                  "when there are parser processes, so the learn does not hold the web process's "
                                  "interpreter against the requests; false = in the ingest writer thread")
    http_parser: Literal["httptools", "h11"] = Field("httptools", description="uvicorn's HTTP/1.1 parser: "
                                                     "httptools (C) or h11 (pure Python, more of the web "
                                                     "process's CPU per cached lookup)")
    event_loop: Literal["uvloop", "asyncio"] = Field("uvloop", description="the web process's event loop: uvloop "
                                                     "(libuv) or Python's asyncio (uvloop is not on Windows)")
    cache_warm_answers: int = Field(8, ge=0, le=256, description="cached lookups the ingest writer recomputes "
                                    "before it marks an upload done (those asked again since computed, most "
                                    "asked first), so readers are not held up by a recomputation after each "
                                    "upload; 0 turns it off")
    min_node_support: float = Field(0.5, ge=0.0, le=1.0, description="task-graph nodes in fewer than this fraction "
                                    "of a task variant's demonstrations are reported, not planned (0 keeps all)")

    @field_validator("token")
    @classmethod
    def _real_token(cls, value: str | None) -> str | None:
        if value is not None and (not value.strip() or value != value.strip()):
            raise ValueError("the token must be non-empty, without surrounding spaces (an empty bearer would "
                             "let anyone write): give a real token, or --no-token for a loopback-only server")
        return value

    @field_validator("cors_origins", "sparql_remote_allow", mode="before")
    @classmethod
    def _comma_separated(cls, value: object) -> object:
        if isinstance(value, str):
            return [o.strip() for o in value.split(",") if o.strip()]
        return value

    @classmethod
    def from_env(cls, **overrides: object) -> Settings:
        """Defaults <- environment <- explicit overrides (those not None)."""
        return cls(**{k: v for k, v in overrides.items() if v is not None})

    @property
    def layout(self) -> DataDir | None:
        """The data directory's layout, or None for a throwaway (in-memory) process."""
        return DataDir(self.data_dir) if self.data_dir else None

    def recordings_dir(self, data: DataDir) -> str:
        """Where the kept recordings are: ``recordings`` if set, else under the data directory ``data``."""
        return self.recordings or data.recordings


@dataclass(frozen=True)
class DataDir:
    """Where a deployment keeps its state: the one place that names the files under ``--data``."""

    root: str

    def write_probe(self, size: int = 64 * 1024) -> str | None:
        """Why the data directory cannot take a write now (full, read-only), or None: ``size`` bytes
        written, synced and removed (``/health`` asks on every call; a few milliseconds). Each call
        writes a file of its own, so concurrent calls (``/health`` from several clients) never
        remove each other's probe (one shared name made them report the directory unwritable)."""
        try:
            fd, path = tempfile.mkstemp(prefix=".write-probe-", dir=self.root)
            try:
                os.write(fd, b"\0" * size)
                os.fsync(fd)
            finally:
                os.close(fd)
                os.unlink(path)
        except OSError as exc:
            reasons = {errno.ENOSPC: "the disk is full", errno.EDQUOT: "the disk quota is used up",
                       errno.EROFS: "the data directory is read-only", errno.EACCES: "the data directory is not writable"}
            return reasons.get(exc.errno or 0, f"the data directory cannot be written ({exc.strerror})")
        return None

    @property
    def store(self) -> str:
        """The embedded (oxigraph, RocksDB) store."""
        return os.path.join(self.root, "store")

    @property
    def arrays(self) -> str:
        """The trajectory array store."""
        return os.path.join(self.root, "arrays")

    @property
    def jobs(self) -> str:
        """The durable job queue (SQLite)."""
        return os.path.join(self.root, "jobs.sqlite")

    @property
    def sparql_checkpoints(self) -> str:
        """Checkpoints of the embedded store that the SPARQL worker processes read (remade at start)."""
        return os.path.join(self.root, "sparql-checkpoints")

    @property
    def recordings(self) -> str:
        """The accepted tracks/1 uploads, content-addressed, kept for re-parsing (``ingest.recordings``)."""
        return os.path.join(self.root, "recordings")

    @property
    def token(self) -> str:
        """The generated write token (mode 0600)."""
        return os.path.join(self.root, "token")
