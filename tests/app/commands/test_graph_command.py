"""`taskkb graph` as a user runs it: binary output is refused on a terminal, written to a file or a pipe."""

from __future__ import annotations

import os
import pty
import subprocess
import sys
from pathlib import Path

from testdata import ROOT


def _graph(args: list[str], **kw: object) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", "graph", *args], cwd=ROOT, timeout=120, **kw)


def test_png_to_a_terminal_is_refused_with_a_hint(truth_files: list[Path]) -> None:
    primary, secondary = pty.openpty()  # stdout is a terminal, as in an interactive shell
    try:
        done = _graph([str(truth_files[0]), "--format", "png"], stdout=secondary, stderr=subprocess.PIPE, text=True)
        os.close(secondary)
        written = b""
        try:
            while chunk := os.read(primary, 4096):
                written += chunk
        except OSError:  # the terminal's other end is closed: everything is read
            pass
    finally:
        os.close(primary)
    assert done.returncode == 2
    assert "-o FILE.png" in done.stderr
    assert b"PNG" not in written


def test_png_to_a_pipe_or_a_file_is_written(truth_files: list[Path], tmp_path: Path) -> None:
    piped = _graph([str(truth_files[0]), "--format", "png"], capture_output=True)
    assert piped.returncode == 0 and piped.stdout[:4] == b"\x89PNG"
    out = tmp_path / "g.png"
    assert _graph([str(truth_files[0]), "--format", "png", "-o", str(out)], capture_output=True).returncode == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
