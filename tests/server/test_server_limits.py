"""Limits that hold before authentication, against a real ``packseq serve`` (issue 19).

Header bombs, slow and idle clients, connection floods, session exhaustion, heavy plans whose client left,
and SIGTERM in the middle of a long request: each case drives a real server process over real sockets.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import time
from pathlib import Path

import httpx
import pytest

from tests.fixtures.server_support import ServerProcess

pytestmark = pytest.mark.slow

TOKEN = "limits-test-token"
# a plan that takes seconds: many objects (the body stays under the 256 KB limit)
BIG = ["banana", "mug", "apple", "sugar box"] * 5000


def connect(server: ServerProcess) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", server.port), timeout=10)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock


def read_all(sock: socket.socket) -> bytes:
    """Everything the server sends until it closes the connection."""
    chunks = []
    while True:
        try:
            chunk = sock.recv(65536)
        except ConnectionResetError:
            break
        if not chunk:
            break
        chunks.append(chunk)
    return b"".join(chunks)


def read_response(sock: socket.socket) -> bytes:
    """One response on a kept-alive connection (by its Content-Length)."""
    data = b""
    while b"\r\n\r\n" not in data:
        data += sock.recv(65536)
    head, _, body = data.partition(b"\r\n\r\n")
    length = next(
        int(line.split(b":")[1]) for line in head.split(b"\r\n") if line.lower().startswith(b"content-length")
    )
    while len(body) < length:
        body += sock.recv(65536)
    return head + b"\r\n\r\n" + body


def error_of(raw: bytes) -> tuple[int, dict]:
    head, _, body = raw.partition(b"\r\n\r\n")
    return int(head.split(b" ", 2)[1]), json.loads(body)["error"]


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def plan_request(port: int, objects: list[str]) -> bytes:
    body = json.dumps({"objects": objects, "beam_width": 16}).encode()
    head = f"POST /v1/plan HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
    head += f"Authorization: Bearer {TOKEN}\r\nContent-Length: {len(body)}\r\n\r\n"
    return head.encode() + body


@pytest.fixture(scope="module")
def server():
    args = ("--header-timeout", "1", "--keep-alive-timeout", "1", "--limit-concurrency", "12")
    with ServerProcess(*args, "--max-sessions-per-client", "3", env={"PACKSEQ_TOKEN": TOKEN}) as running:
        yield running


def test_a_header_bomb_gets_431_and_the_server_stays_up(server) -> None:
    sock = connect(server)
    try:
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Bomb: ")
        for _ in range(64):  # 4 MB of one header, far past the 16 KB limit
            try:
                sock.sendall(b"a" * 65536)
            except (BrokenPipeError, ConnectionResetError):
                break
        status, error = error_of(read_all(sock))
    finally:
        sock.close()
    assert status == 431 and error["code"] == "headers_too_large" and "16384 bytes" in error["message"]
    assert httpx.get(server.url + "/healthz", timeout=2).status_code == 200
    # headers just under the limit are served
    ok = httpx.get(server.url + "/healthz", headers={"X-Fill": "a" * 15_000}, timeout=2)
    assert ok.status_code == 200


def test_a_client_that_never_finishes_its_headers_gets_408(server) -> None:
    sock = connect(server)
    try:
        t0 = time.monotonic()
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
        for _ in range(3):  # trickling bytes does not extend the deadline
            time.sleep(0.3)
            sock.sendall(b"X-A: b\r\n")
        status, error = error_of(read_all(sock))
        waited = time.monotonic() - t0
    finally:
        sock.close()
    assert status == 408 and error["code"] == "header_timeout"
    assert 0.9 < waited < 5.0


def test_idle_connections_are_closed(server) -> None:
    silent = connect(server)  # never sends a byte: closed after the header timeout, without an answer
    kept = connect(server)  # one request, then idle on keep-alive: closed after the keep-alive timeout
    try:
        kept.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        assert read_response(kept).startswith(b"HTTP/1.1 200")
        t0 = time.monotonic()
        assert read_all(silent) == b""
        assert read_all(kept) == b""
        assert time.monotonic() - t0 < 5.0
    finally:
        silent.close()
        kept.close()


def test_a_flood_of_slow_connections_does_not_lock_out_healthz(server) -> None:
    flood = []
    try:
        for _ in range(60):  # five times the worker's connection limit, each stuck in its headers
            sock = connect(server)
            sock.sendall(b"GET /healthz HTTP/1.1\r\n")
            flood.append(sock)
        for _ in range(10):
            assert httpx.get(server.url + "/healthz", timeout=2).status_code == 200
        shed = [s for s in flood[:40] if s.recv(65536).startswith(b"HTTP/1.1 503")]
        assert len(shed) >= 30, "the oldest slow connections were not shed"
    finally:
        for sock in flood:
            sock.close()


def test_beyond_the_limit_with_every_connection_busy_is_503() -> None:
    busy = []
    # its own server: a deadline long enough that the busy requests outlast a loaded machine's connects
    with ServerProcess("--limit-concurrency", "12", "--header-timeout", "60") as server:
        try:
            for _ in range(12):  # requests in progress: headers sent, body still to come
                sock = connect(server)
                sock.sendall(plan_request(server.port, ["banana"]).split(b"\r\n\r\n")[0] + b"\r\n\r\n")
                busy.append(sock)
            time.sleep(0.3)
            r = httpx.get(server.url + "/healthz", timeout=2)
            assert r.status_code == 503 and r.json()["error"]["code"] == "server_busy"
        finally:
            for sock in busy:
                sock.close()
        time.sleep(0.3)
        assert httpx.get(server.url + "/healthz", timeout=2).status_code == 200


def test_sessions_are_limited_per_client(server) -> None:
    http = httpx.Client(base_url=server.url, headers={"Authorization": f"Bearer {TOKEN}"}, timeout=5)
    ids = []
    for _ in range(3):
        r = http.post("/v1/sessions", json={"objects": ["banana", "mug"]})
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
    r = http.post("/v1/sessions", json={"objects": ["banana", "mug"]})
    assert r.status_code == 429 and r.json()["error"]["code"] == "too_many_sessions"
    assert "127.0.0.1 already holds 3" in r.json()["error"]["message"]
    assert http.delete(f"/v1/sessions/{ids.pop()}").status_code == 204
    assert http.post("/v1/sessions", json={"objects": ["banana", "mug"]}).status_code == 201


def test_a_heavy_plan_stops_when_its_client_leaves() -> None:
    with ServerProcess("--max-objects", "100000", env={"PACKSEQ_TOKEN": TOKEN}) as server:
        assert server.proc is not None
        socks = [connect(server) for _ in range(3)]
        for sock in socks:
            sock.sendall(plan_request(server.port, BIG))
        time.sleep(0.5)
        t0, cpu0 = time.monotonic(), cpu_seconds(server.proc.pid)
        time.sleep(1.0)
        busy = (cpu_seconds(server.proc.pid) - cpu0) / (time.monotonic() - t0)
        assert busy > 0.02, f"the plans were not computing ({busy:.0%} of a core)"
        for sock in socks:
            sock.close()
        time.sleep(0.5)  # the watcher sees the disconnect; the threads stop at their next bytecode
        t0, cpu0 = time.monotonic(), cpu_seconds(server.proc.pid)
        time.sleep(1.5)
        idle = (cpu_seconds(server.proc.pid) - cpu0) / (time.monotonic() - t0)
        # an idle server uses about 1% of a core; the machine's load scales both figures alike
        assert idle < busy / 4, f"the server kept computing after its clients left ({idle:.0%} of a core; {busy:.0%})"
        assert httpx.get(server.url + "/healthz", timeout=2).status_code == 200


@pytest.mark.parametrize("workers", ["1", "2"])
def test_sigterm_in_a_long_request_stops_within_the_grace_period(workers) -> None:
    args = ("--max-objects", "100000", "--graceful-timeout", "1", "--workers", workers)
    with ServerProcess(*args, env={"PACKSEQ_TOKEN": TOKEN}) as server:
        assert server.proc is not None
        socks = [connect(server) for _ in range(5)]  # about 10 s of planning between them, more on a loaded machine
        for sock in socks:
            sock.sendall(plan_request(server.port, BIG))
        time.sleep(1.0)
        t0 = time.monotonic()
        server.proc.send_signal(signal.SIGTERM)
        server.proc.wait(30)
        stopped = time.monotonic() - t0
        for sock in socks:
            sock.close()
        assert stopped < 4.0, f"SIGTERM took {stopped:.1f} s with a 1 s grace period"


def test_an_empty_token_variable_is_refused(capsys, monkeypatch) -> None:
    from packseq.cli.main import main

    monkeypatch.setenv("PACKSEQ_TOKEN", "")
    assert main(["serve", "--port", "1"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "PACKSEQ_TOKEN is set but empty" in err[0]
    assert main(["serve", "--token", ""]) == 1
    assert "token must not be empty" in capsys.readouterr().err
