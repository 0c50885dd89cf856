"""``/healthz`` latency while a real 2-worker ``packseq serve`` is abused (issue 19).

    .venv/bin/python bench/abuse.py [--seconds 6] [--slow 3000] [--nice -10] [--json]
    .venv/bin/python bench/abuse.py --src /path/to/other/checkout/src   # the same against other code

Scenarios, each for ``--seconds`` while a separate probe process sends ``GET /healthz`` on a new
connection every 20 ms (as a load balancer would; a probe unanswered within 3 s counts as failed):

* *idle*: nothing else (the baseline of the other rows);
* *header bomb*: 4 connections each stream one header as fast as they can (up to 64 MB each), reconnecting
  when the server closes them;
* *slow clients*: ``--slow`` connections that send a request line and then one header byte per second,
  never finishing (a slowloris);
* *heavy plans*: 8 connections kept busy with new 48-object, beam-16 plans (never cached).

The server starts with an open-file soft limit of 1,024 (a common default; the hard limit is left as it
is), so the slow-client row shows what raising it at start-up does. The server runs the code that
``--src`` names (default: this checkout's ``src``), so running the script once with the main checkout's
sources and once with these gives the before/after table.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import random
import resource
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from serve import OBJECTS_24, free_port, percentile, read_response, request_bytes  # noqa: E402

PROBE_EVERY_S = 0.02
PROBE_TIMEOUT_S = 3.0
SERVER_SOFT_FILES = 1024


def start_server(src: Path, port: int) -> subprocess.Popen[bytes]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PACKSEQ_")}
    env["PYTHONPATH"] = str(src)

    def low_file_limit() -> None:
        _, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
        resource.setrlimit(resource.RLIMIT_NOFILE, (min(SERVER_SOFT_FILES, hard), hard))

    cmd = [sys.executable, "-c", "from packseq.cli.main import run; run()", "serve", "--port", str(port)]
    cmd += ["--workers", "2", "--log-level", "critical"]
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, preexec_fn=low_file_limit
    )
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"server exited with {proc.returncode}")
        if probe_once(port) is not None:
            return proc
        time.sleep(0.2)
    proc.kill()
    raise SystemExit("server did not answer within 90 s")


def probe_once(port: int) -> float | None:
    """Seconds for one ``GET /healthz`` on a new connection, or None if it failed or took over 3 s."""
    t0 = time.perf_counter()
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=PROBE_TIMEOUT_S) as sock:
            sock.settimeout(max(0.01, PROBE_TIMEOUT_S - (time.perf_counter() - t0)))
            sock.sendall(request_bytes("GET", "/healthz", None, port))
            data = b""
            while b'"ok"' not in data:
                chunk = sock.recv(4096)
                if not chunk:
                    return None
                data += chunk
            if not data.startswith(b"HTTP/1.1 200"):
                return None
    except OSError:
        return None
    return time.perf_counter() - t0


def probe_loop(port: int, seconds: float, out: mp.connection.Connection) -> None:
    times: list[float | None] = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        t0 = time.monotonic()
        times.append(probe_once(port))
        time.sleep(max(0.0, PROBE_EVERY_S - (time.monotonic() - t0)))
    out.send(times)


# --- attackers ----------------------------------------------------------------------------------------


async def header_bomb(port: int, stop: float) -> None:
    chunk = b"a" * 65536

    async def one() -> None:
        while time.monotonic() < stop:
            try:
                _, writer = await asyncio.open_connection("127.0.0.1", port)
                writer.write(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Bomb: ")
                for _ in range(1024):  # 64 MB
                    if time.monotonic() >= stop:
                        break
                    writer.write(chunk)
                    await writer.drain()
                writer.close()
            except OSError:
                await asyncio.sleep(0.05)

    await asyncio.gather(*(one() for _ in range(4)))


async def slow_clients(port: int, stop: float, count: int) -> None:
    writers: list[asyncio.StreamWriter] = []
    for _ in range(count):
        if time.monotonic() >= stop:
            break
        try:
            _, writer = await asyncio.wait_for(asyncio.open_connection("127.0.0.1", port), 2.0)
        except (OSError, TimeoutError):
            continue
        writer.write(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ")
        writers.append(writer)
    while time.monotonic() < stop:
        await asyncio.sleep(1.0)
        for writer in writers:
            if not writer.is_closing():
                writer.write(b"a")
    for writer in writers:
        writer.close()


async def heavy_plans(port: int, stop: float) -> None:
    rng = random.Random(0)

    async def one() -> None:
        reader, writer = await asyncio.open_connection("127.0.0.1", port)
        while time.monotonic() < stop:
            objects = rng.sample(OBJECTS_24 * 2, 48)
            body = json.dumps({"objects": objects, "beam_width": 16}).encode()
            writer.write(request_bytes("POST", "/v1/plan", body, port))
            status, answer = await read_response(reader)
            if status != 200:
                raise RuntimeError(f"plan: HTTP {status} {answer[:200]!r}")
        writer.close()

    await asyncio.gather(*(one() for _ in range(8)))


def run_scenario(name: str, port: int, seconds: float, slow: int) -> dict:
    receiver, sender = mp.Pipe(duplex=False)
    probe = mp.get_context("fork").Process(target=probe_loop, args=(port, seconds, sender))
    stop = time.monotonic() + seconds
    probe.start()
    if name == "header bomb":
        asyncio.run(header_bomb(port, stop))
    elif name == "slow clients":
        asyncio.run(slow_clients(port, stop, slow))
    elif name == "heavy plans":
        asyncio.run(heavy_plans(port, stop))
    times = receiver.recv()
    probe.join()
    ok = [t * 1000 for t in times if t is not None]
    failed = len(times) - len(ok)
    return {
        "scenario": name,
        "probes": len(times),
        "failed": failed,
        "p50_ms": round(statistics.median(ok), 2) if ok else None,
        "p99_ms": round(percentile(ok, 0.99), 2) if ok else None,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--src", type=Path, default=ROOT / "src", help="the packseq sources the server runs")
    parser.add_argument("--seconds", type=float, default=6.0, help="length of each scenario")
    parser.add_argument("--slow", type=int, default=3000, help="connections in the slow-client scenario")
    parser.add_argument("--json", action="store_true")
    parser.add_argument(
        "--nice", type=int, default=0, help="niceness increment for this script and the server (negative needs root)"
    )
    args = parser.parse_args(argv)
    if args.nice:
        os.nice(args.nice)  # the server and the probe inherit it
    _, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))  # this client holds the slow connections
    port = free_port()
    proc = start_server(args.src, port)
    rows = []
    try:
        for name in ("idle", "header bomb", "slow clients", "heavy plans"):
            rows.append(run_scenario(name, port, args.seconds, args.slow))
            time.sleep(1.0)  # let the server settle between scenarios
    finally:
        proc.terminate()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
    load = round(os.getloadavg()[0], 2)
    summary = {"src": str(args.src), "load_average_1min": load, "niceness": os.nice(0), "rows": rows}
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    idle = rows[0]
    print(f"packseq serve --workers 2 ({args.src}), server soft limit {SERVER_SOFT_FILES} open files at start")
    print(f"  /healthz on a new connection every {PROBE_EVERY_S * 1000:.0f} ms, failed = no answer in 3 s")
    print(f"  machine: {os.cpu_count()} cores, load average {load} at the end, niceness {summary['niceness']}")
    print(f"{'scenario':<14} {'probes':>6} {'failed':>6} {'p50 ms':>8} {'p99 ms':>8} {'p50/idle':>8}")
    for r in rows:
        ratio = f"{r['p50_ms'] / idle['p50_ms']:.1f}" if r["p50_ms"] and idle["p50_ms"] else "-"
        p50 = f"{r['p50_ms']:.2f}" if r["p50_ms"] is not None else "-"
        p99 = f"{r['p99_ms']:.2f}" if r["p99_ms"] is not None else "-"
        print(f"{r['scenario']:<14} {r['probes']:>6} {r['failed']:>6} {p50:>8} {p99:>8} {ratio:>8}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
