"""``virtuoso-t +foreground +configfile`` (Debian's ``virtuoso-opensource``) as a child process.

A temp dir holds the database and a ``virtuoso.ini`` with free loopback ports (SQL and HTTP); the
SPARQL grants go through ``isql-vt``: updates are allowed for the ``dba`` user on ``/sparql-auth``
(HTTP Digest), never for the anonymous ``SPARQL`` user, so the tests exercise credentials.
"""

from __future__ import annotations

import shutil
import subprocess
import time
import urllib.request
from pathlib import Path

from oxiserver import ServerProcess, free_port

VIRTUOSO = shutil.which("virtuoso-t") or "/usr/bin/virtuoso-t"
ISQL = shutil.which("isql-vt") or "/usr/bin/isql-vt"
PASSWORD = "taskkb-test"  # the dba password the fixture sets (the default `dba` is changed at once)

_INI = """[Database]
DatabaseFile = {d}/virtuoso.db
ErrorLogFile = {d}/virtuoso.log
LockFile = {d}/virtuoso.lck
TransactionFile = {d}/virtuoso.trx
xa_persistent_file = {d}/virtuoso.pxa
ErrorLogLevel = 7
FileExtend = 200
MaxCheckpointRemap = 2000
Striping = 0
TempStorage = TempDatabase

[TempDatabase]
DatabaseFile = {d}/virtuoso-temp.db
TransactionFile = {d}/virtuoso-temp.trx
MaxCheckpointRemap = 2000
Striping = 0

[Parameters]
ServerPort = 127.0.0.1:{sql}
DisableUnixSocket = 1
MaxClientConnections = 10
CheckpointInterval = 60
CaseMode = 2
DirsAllowed = ., {d}
NumberOfBuffers = 10000
MaxDirtyBuffers = 6000
ThreadsPerQuery = 2
AsyncQueueMaxThreads = 4
MaxQueryMem = 256M

[HTTPServer]
ServerPort = 127.0.0.1:{http}
ServerRoot = {d}/vsp
MaxClientConnections = 10
ServerThreads = 10
EnabledDavVSP = 0
Charset = UTF-8

[SPARQL]
ResultSetMaxRows = 10000
MaxQueryCostEstimationTime = 400
MaxQueryExecutionTime = 60
"""


class VirtuosoServer(ServerProcess):
    """One Virtuoso instance in ``location`` on free loopback ports."""

    stop_timeout = 30.0  # a checkpoint on shutdown

    def __init__(self, location: Path):
        self.location = location
        self.sql_port = free_port()
        self.http_port = free_port()
        self.proc: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.http_port}"

    @property
    def store_url(self) -> str:
        """``TASKKB_STORE`` for this instance (the dba credentials in the URL)."""
        return f"virtuoso+http://dba:{PASSWORD}@127.0.0.1:{self.http_port}"

    def isql(self, sql: str, password: str = PASSWORD) -> str:
        """Run SQL through ``isql-vt`` (raises on an error)."""
        out = subprocess.run([ISQL, f"127.0.0.1:{self.sql_port}", "dba", password, f"exec={sql}"],
                             capture_output=True, text=True, timeout=60)
        if out.returncode != 0 or "*** Error" in out.stdout + out.stderr:
            raise RuntimeError(f"isql {sql!r}: {out.stdout}{out.stderr}")
        return out.stdout

    def start(self) -> None:
        d = self.location
        (d / "vsp").mkdir(parents=True, exist_ok=True)
        ini = d / "virtuoso.ini"
        ini.write_text(_INI.format(d=d, sql=self.sql_port, http=self.http_port))
        self.proc = subprocess.Popen([VIRTUOSO, "+foreground", "+configfile", str(ini)], cwd=d,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                log = (d / "virtuoso.log").read_text() if (d / "virtuoso.log").exists() else ""
                raise RuntimeError(f"virtuoso-t exited: {log[-2000:]}")
            try:
                with urllib.request.urlopen(f"{self.url}/sparql?query=ASK%7B%7D", timeout=2):
                    break
            except OSError:
                time.sleep(0.2)
        else:
            raise RuntimeError("virtuoso-t did not come up")
        self.isql(f"user_set_password('dba', '{PASSWORD}')", password="dba")
        # updates for dba on /sparql-auth only: the anonymous SPARQL user stays read-only
        self.isql("grant SPARQL_UPDATE to \"dba\"")
