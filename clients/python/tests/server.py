"""A real `wmrlab serve` for the client's tests: a scratch data directory, a free port
(--port 0, read back from the "listening on" line), stopped with SIGTERM at the end."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import List, Optional

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parents[2]  # clients/python/tests -> the repository
LISTENING = re.compile(r"listening on http://(\S+?):(\d+)/")


def binary() -> str:
    """WMRLAB_BINARY (CTest sets it), else build/wmrlab in the source tree."""
    path = os.path.abspath(os.environ.get("WMRLAB_BINARY") or str(SOURCE / "build" / "wmrlab"))
    if not os.access(path, os.X_OK):
        sys.exit(f"no wmrlab binary at {path}: build it or set WMRLAB_BINARY")
    return path


class Server:
    def __init__(self, args: Optional[List[str]] = None, token: Optional[str] = None) -> None:
        self.args = list(args or [])
        self.env = dict(os.environ)
        self.env.pop("WMRLAB_TOKEN", None)
        if token:
            self.env["WMRLAB_TOKEN"] = token
        self.data_dir = tempfile.mkdtemp(prefix="wmrlab-python-")
        self.proc: Optional[subprocess.Popen] = None
        self.port = 0
        self.output: List[str] = []

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self) -> "Server":
        command = [binary(), "serve", "--host", "127.0.0.1", "--port", "0", "--data-dir", self.data_dir] + self.args
        self.proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     cwd=str(SOURCE), env=self.env)
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.output.append(line)
            match = LISTENING.search(line)
            if match:
                self.port = int(match.group(2))
                break
        if not self.port:
            self.proc.wait(timeout=10)
            raise RuntimeError("wmrlab serve did not start:\n" + "".join(self.output))
        # Keep reading, so that a chatty server never blocks on a full pipe.
        threading.Thread(target=self._drain, daemon=True).start()
        return self

    def _drain(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        for line in self.proc.stdout:
            self.output.append(line)

    def stop(self) -> int:
        code = 0
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                code = self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                code = self.proc.wait()
        shutil.rmtree(self.data_dir, ignore_errors=True)
        return code
