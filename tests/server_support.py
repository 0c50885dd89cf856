"""Helpers for the server and client tests: a small model, and a real ``packseq serve`` in a subprocess."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import warnings
from pathlib import Path

import httpx

# Orders over a few BoxED objects, shaped like the thesis's (heavy and large first, fragile last).
ORDERS = [
    ["021 bleach cleanser", "003 cracker box", "004 sugar box", "011 banana", "012 strawberry"],
    ["003 cracker box", "006 mustard bottle", "004 sugar box", "013 apple", "012 strawberry"],
    ["021 bleach cleanser", "006 mustard bottle", "003 cracker box", "013 apple", "011 banana"],
    ["004 sugar box", "003 cracker box", "025 mug", "011 banana", "012 strawberry"],
    ["003 cracker box", "004 sugar box", "025 mug", "013 apple", "012 strawberry", "058 golf ball"],
    ["021 bleach cleanser", "004 sugar box", "006 mustard bottle", "025 mug", "058 golf ball", "012 strawberry"],
] * 4

OBJECTS = ["cracker box", "banana", "strawberry", "bleach cleanser", "sugar box", "mug"]


def make_model():
    """A model trained in a fraction of a second on :data:`ORDERS`."""
    from packseq.training import train_model

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return train_model(ORDERS, source="tests")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ServerProcess:
    """``packseq serve`` in a subprocess on a free loopback port; waits until /healthz answers."""

    def __init__(self, *args: str, env: dict[str, str] | None = None, timeout: float = 60.0) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.args = ["--port", str(self.port), *args]
        # the server sees only the PACKSEQ_* settings a test gives it, not the developer's own
        inherited = {k: v for k, v in os.environ.items() if not k.startswith("PACKSEQ_")}
        self.env = {**inherited, **(env or {})}
        self.timeout = timeout
        self.proc: subprocess.Popen[bytes] | None = None
        self.stderr = b""

    def __enter__(self) -> ServerProcess:
        cmd = [sys.executable, "-c", "import sys; from packseq.cli.main import run; sys.argv[0] = 'packseq'; run()"]
        self.proc = subprocess.Popen(
            [*cmd, "serve", *self.args], env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                self.stderr = self.proc.stderr.read() if self.proc.stderr else b""
                raise RuntimeError(f"server exited with {self.proc.returncode}: {self.stderr.decode()}")
            try:
                if httpx.get(self.url + "/healthz", timeout=1.0).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        self.__exit__()
        raise RuntimeError(f"server did not answer on {self.url} within {self.timeout} s")

    def __exit__(self, *exc: object) -> None:
        if self.proc is None:
            return
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)
        if self.proc.stderr:
            self.stderr += self.proc.stderr.read()
            self.proc.stderr.close()


def write_model(path: Path) -> Path:
    """Save :func:`make_model` to ``path``."""
    from packseq.modelfile import save_model

    return save_model(make_model(), path)
