"""A real ``packseq serve`` with a bad model exits 1 with one line before it binds (issue 19 §3)."""

from __future__ import annotations

import copy
import os
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import orjson
import pytest

from packseq.modelfile import default_model_bytes
from tests.fixtures.server_support import free_port

pytest.importorskip("uvicorn")


def _serve(model: Path, port: int) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PACKSEQ_")}
    code = "import sys; from packseq.cli.main import run; sys.argv[0] = 'packseq'; run()"
    return subprocess.run(
        [sys.executable, "-c", code, "serve", "--model", str(model), "--port", str(port)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def _nothing_listens(port: int) -> bool:
    with socket.socket() as sock:
        return sock.connect_ex(("127.0.0.1", port)) != 0


def _write(tmp_path: Path, change: Any) -> Path:
    doc = orjson.loads(default_model_bytes())
    doc = copy.deepcopy(doc)
    change(doc)
    path = tmp_path / "bad.json"
    path.write_bytes(orjson.dumps(doc))
    return path


def test_overflowing_weights_fail_before_binding(tmp_path: Path) -> None:
    path = _write(tmp_path, lambda d: d["families"]["attributes"]["weights"].__setitem__(0, 1e308))
    port = free_port()
    done = _serve(path, port)
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("error: ") and "families['attributes'].weights[0]: expected a finite number" in lines[0]
    assert _nothing_listens(port)


def test_a_model_that_cannot_plan_its_vocabulary_fails_its_probe_before_binding(tmp_path: Path) -> None:
    path = _write(tmp_path, lambda d: d["vocabulary"].append("999 nothing known"))
    port = free_port()
    done = _serve(path, port)
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "a probe plan with the default method of 25 objects fails: unknown object '999 nothing known'" in lines[0]
    assert _nothing_listens(port)
