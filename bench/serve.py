"""Latency and throughput of ``packseq serve`` on loopback.

    .venv/bin/python bench/serve.py [--workers 2] [--requests 4000] [--concurrency 8] [--time-cap 60] [--json]
    .venv/bin/python bench/serve.py --heavy [--workers 2] [--concurrency 8]

Targets (issue 4): p99 under 5 ms for ``POST /v1/plan`` with the 24 BoxED objects, and at least 1,000
requests/s with 2 workers. ``--heavy`` (issue 19): ``GET /healthz`` p99 under 5 ms while ``--concurrency``
connections keep the workers busy with 48-object, beam-16 plans (which run in the work pool, off the loop).

The machine has two cores, shared by the server, this client and whatever else runs: ``req/s`` and p99 are
what this run got, the load average is printed with them, and ``cpu ms/req`` (user + system time of the
server's workers, from /proc, per request) gives the capacity the workers would have with their cores to
themselves, a figure that other processes barely move.

The script starts ``packseq serve`` in a subprocess on a free loopback port (default model, no access log)
and drives it with a small asyncio HTTP/1.1 keep-alive client (raw sockets, so the client costs little
of the two cores it shares with the server). Two phases per route, each a fixed request count with a time
cap: *latency* (one connection, one request at a time: what a Unity client waiting for its answer sees)
and *throughput* (``--concurrency`` connections kept busy). Every answer is checked (status 200, and for
the first one the JSON body). The baselines, measured in the same run: ``GET /healthz`` on the same server
(the cost of HTTP + uvicorn + FastAPI with no work), and the same plan computed in-process with
``Planner.plan`` (the work with no HTTP).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import socket
import statistics
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
OBJECTS_24 = [
    "002 masterchef can", "003 cracker box", "004 sugar box", "005 tomato soup can", "006 mustard bottle",
    "007 tuna fish can", "008 pudding box", "010 potted meat can", "011 banana", "012 strawberry", "013 apple",
    "014 lemon", "015 peach", "016 pear", "017 orange", "018 plum", "021 bleach cleanser", "025 mug",
    "057 racquetball", "058 golf ball", "100 half egg carton", "101 bread", "102 toothbrush", "103 toothpaste",
]  # fmt: skip


HEALTH = "GET /healthz"
PLAN_SAME = "POST /v1/plan (same)"
PLAN_NEW = "POST /v1/plan (new)"


@dataclass
class Phase:
    route: str
    phase: str
    concurrency: int
    requests: int
    seconds: float
    p50_ms: float
    p99_ms: float
    max_ms: float
    rps: float
    server_cpu_ms: float  # CPU time the server's workers spent per request (user + system)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def request_bytes(method: str, path: str, body: bytes | None, port: int) -> bytes:
    head = f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
    if body is not None:
        head += f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n"
    return head.encode() + b"\r\n" + (body or b"")


async def read_response(reader: asyncio.StreamReader) -> tuple[int, bytes]:
    head = await reader.readuntil(b"\r\n\r\n")
    lines = head.split(b"\r\n")
    status = int(lines[0].split(b" ", 2)[1])
    length = 0
    for line in lines[1:]:
        if line[:15].lower() == b"content-length:":
            length = int(line[15:])
    body = await reader.readexactly(length) if length else b""
    return status, body


async def drive(
    port: int, raws: list[bytes], total: int, concurrency: int, time_cap: float
) -> tuple[list[float], float]:
    """Send ``total`` requests (cycling through ``raws``) over ``concurrency`` keep-alive connections."""
    latencies: list[float] = []
    remaining = [total]
    sent = [0]
    deadline = time.perf_counter() + time_cap

    async def connection() -> None:
        reader, writer = await asyncio.open_connection("127.0.0.1", port)
        sock = writer.get_extra_info("socket")
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        try:
            while remaining[0] > 0 and time.perf_counter() < deadline:
                remaining[0] -= 1
                raw = raws[sent[0] % len(raws)]
                sent[0] += 1
                t0 = time.perf_counter()
                writer.write(raw)
                status, body = await read_response(reader)
                latencies.append(time.perf_counter() - t0)
                if status != 200:
                    raise RuntimeError(f"HTTP {status}: {body[:200]!r}")
        finally:
            writer.close()

    start = time.perf_counter()
    await asyncio.gather(*(connection() for _ in range(concurrency)))
    return latencies, time.perf_counter() - start


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    index = min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))
    return ordered[index]


def cpu_seconds(pids: set[int]) -> float:
    """User + system CPU time of these processes so far (Linux /proc)."""
    total = 0
    for pid in pids:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        total += int(fields[11]) + int(fields[12])  # utime, stime (fields 14 and 15 of stat)
    return total / os.sysconf("SC_CLK_TCK")


def run_phase(
    port: int,
    pids: set[int],
    route: str,
    raws: list[bytes],
    warm: list[bytes],
    phase: str,
    total: int,
    concurrency: int,
    cap: float,
) -> Phase:
    asyncio.run(drive(port, warm, min(200, total), concurrency, cap))  # warm-up, not counted
    cpu0 = cpu_seconds(pids)
    latencies, seconds = asyncio.run(drive(port, raws, total, concurrency, cap))
    cpu = cpu_seconds(pids) - cpu0
    ms = [x * 1000 for x in latencies]
    return Phase(
        route,
        phase,
        concurrency,
        len(ms),
        round(seconds, 3),
        round(statistics.median(ms), 3),
        round(percentile(ms, 0.99), 3),
        round(max(ms), 3),
        round(len(ms) / seconds, 1),
        round(cpu * 1000 / len(ms), 3),
    )


def in_process_plan(repeat: int, method: str | None) -> tuple[float, float]:
    """p50 and p99 (ms) of ``Planner.plan`` on the 24 objects, as the server calls it."""
    import gc

    from packseq.modelfile import load_model
    from packseq.planning.planner import Planner

    planner = Planner(load_model(None), method=method)
    planner.plan(OBJECTS_24)
    gc.collect()
    gc.freeze()  # as the server does after start-up: gen-2 collections then skip the model
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        planner.plan(OBJECTS_24)
        times.append((time.perf_counter() - t0) * 1000)
    return statistics.median(times), percentile(times, 0.99)


def start_server(workers: int, port: int) -> tuple[subprocess.Popen[bytes], set[int]]:
    """The server process and the pids of the processes that answer requests."""
    cmd = [sys.executable, "-c", "from packseq.cli.main import run; run()", "serve"]
    cmd += ["--port", str(port), "--workers", str(workers), "--log-level", "error"]
    env = {k: v for k, v in os.environ.items() if k != "PACKSEQ_TOKEN"}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    pids = set()
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"server exited: {proc.stderr.read().decode() if proc.stderr else ''}")
        try:
            with httpx.Client(limits=httpx.Limits(max_keepalive_connections=0)) as http:
                for _ in range(4 * workers):
                    pids.add(http.get(f"http://127.0.0.1:{port}/healthz", timeout=1).json()["worker"])
            if len(pids) >= workers:
                return proc, pids
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    proc.terminate()
    raise SystemExit(f"server did not start {workers} worker(s) within 60 s (saw {len(pids)})")


def heavy_load(port: int, raws: list[bytes], seconds: float, concurrency: int) -> None:
    """``concurrency`` connections busy with ``raws`` (new plans) for ``seconds`` (run in a child process)."""
    asyncio.run(drive(port, raws, 10**9, concurrency, seconds))


def probe_healthz(port: int, seconds: float) -> list[float]:
    """Milliseconds of ``GET /healthz``, each on a new connection (so the kernel spreads them over the
    workers, as a load balancer's probes are), one after another for ``seconds``."""
    raw = request_bytes("GET", "/healthz", None, port)
    times = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        t0 = time.perf_counter()
        with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.sendall(raw)
            data = b""
            while b"}" not in data:
                chunk = sock.recv(4096)
                if not chunk:
                    raise RuntimeError("/healthz: connection closed without an answer")
                data += chunk
        if not data.startswith(b"HTTP/1.1 200"):
            raise RuntimeError(f"/healthz: {data[:100]!r}")
        times.append((time.perf_counter() - t0) * 1000)
    return times


def run_heavy(args: argparse.Namespace) -> int:
    """``--heavy``: /healthz latency, idle and while heavy plans keep the workers busy."""
    import multiprocessing as mp

    port = free_port()
    rng = random.Random(1)
    # more bodies than the load sends: the server's answer cache never hits
    raws = [
        request_bytes("POST", "/v1/plan", json.dumps({"objects": rng.sample(OBJECTS_24 * 2, 48), "beam_width": 16})
                      .encode(), port)
        for _ in range(20_000)
    ]  # fmt: skip
    proc, pids = start_server(args.workers, port)
    seconds = min(args.time_cap, 8.0)
    try:
        probe_healthz(port, 1.0)  # warm-up
        idle = probe_healthz(port, seconds)
        load = mp.get_context("fork").Process(target=heavy_load, args=(port, raws, seconds + 4, args.concurrency))
        load.start()
        time.sleep(1.5)  # the load is running
        cpu0 = cpu_seconds(pids)
        busy = probe_healthz(port, seconds)
        cpu = cpu_seconds(pids) - cpu0
        load.terminate()
        load.join()
    finally:
        proc.terminate()
        proc.wait(30)

    def figures(ms: list[float]) -> dict:
        return {"probes": len(ms), "p50_ms": round(statistics.median(ms), 3), "p99_ms": round(percentile(ms, 0.99), 3)}

    summary = {
        "workers": args.workers,
        "load_average_1min": round(os.getloadavg()[0], 2),
        "niceness": os.nice(0),
        "heavy_connections": args.concurrency,
        "idle": figures(idle),
        "heavy": figures(busy),
        # how busy the workers were: a run where they were not is no test
        "server_cores_busy": round(cpu / seconds, 2),
    }
    summary["ratio_p99_to_idle"] = round(summary["heavy"]["p99_ms"] / summary["idle"]["p99_ms"], 2)
    summary["target_p99_under_5ms"] = summary["heavy"]["p99_ms"] < 5.0
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(
        f"packseq serve, {args.workers} worker(s): GET /healthz on a new connection each, idle and while "
        f"{args.concurrency} connections send new 48-object beam-16 plans"
    )
    print(
        f"  load average {summary['load_average_1min']}, niceness {summary['niceness']}; the workers used "
        f"{summary['server_cores_busy']} cores during the heavy phase"
    )
    print(f"{'phase':<12} {'probes':>7} {'p50 ms':>8} {'p99 ms':>8}")
    for name, row in (("idle", summary["idle"]), ("heavy plans", summary["heavy"])):
        print(f"{name:<12} {row['probes']:>7} {row['p50_ms']:>8.3f} {row['p99_ms']:>8.3f}")
    verdict = "PASS" if summary["target_p99_under_5ms"] else "FAIL"
    p99 = summary["heavy"]["p99_ms"]
    print(f"/healthz p99 under heavy plans: {p99:.3f} ms ({verdict} < 5 ms), x{summary['ratio_p99_to_idle']} of idle")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default=None, help="planning method in every request (default: the model's)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--requests", type=int, default=4000, help="requests per phase")
    parser.add_argument("--concurrency", type=int, default=8, help="connections in the throughput phase")
    parser.add_argument("--time-cap", type=float, default=60.0, help="seconds per phase at most")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument(
        "--nice",
        type=int,
        default=0,
        help="niceness increment for this client and the server (negative needs root): on a shared machine, "
        "-10 approximates a dedicated one",
    )
    parser.add_argument(
        "--heavy",
        action="store_true",
        help="measure /healthz while --concurrency connections send 48-object beam-16 plans (issue 19)",
    )
    args = parser.parse_args(argv)
    if args.nice:
        os.nice(args.nice)  # the server subprocess inherits it
    if args.heavy:
        return run_heavy(args)

    port = free_port()
    rng = random.Random(0)

    options = {} if args.method is None else {"method": args.method}

    def plan_request(objects: list[str]) -> bytes:
        return request_bytes("POST", "/v1/plan", json.dumps({"objects": objects, **options}).encode(), port)

    def shuffled() -> list[str]:
        return rng.sample(OBJECTS_24, len(OBJECTS_24))

    health = [request_bytes("GET", "/healthz", None, port)]
    same = [plan_request(OBJECTS_24)]
    # a new order of the 24 objects for every request: the server's answer cache never hits
    fresh = [plan_request(shuffled()) for _ in range(2 * args.requests)]
    fresh_warm = [plan_request(shuffled()) for _ in range(200)]
    routes = {HEALTH: (health, health), PLAN_SAME: (same, same), PLAN_NEW: (fresh, fresh_warm)}
    proc, pids = start_server(args.workers, port)
    phases: list[Phase] = []
    try:
        # check the answer once, properly
        answer = httpx.post(f"http://127.0.0.1:{port}/v1/plan", json={"objects": OBJECTS_24, **options}).json()
        if sorted(answer["plan"]) != sorted(OBJECTS_24):
            raise SystemExit(f"/v1/plan did not order the 24 objects: {answer}")
        for route, (raws, warm) in routes.items():
            # the latency phase uses the first half of the fresh bodies, the throughput phase the second
            half = raws[: args.requests] if len(raws) > 1 else raws
            phases.append(run_phase(port, pids, route, half, warm, "latency", args.requests, 1, args.time_cap))
            half = raws[args.requests :] if len(raws) > 1 else raws
            conc = args.concurrency
            phases.append(run_phase(port, pids, route, half, warm, "throughput", args.requests, conc, args.time_cap))
    finally:
        proc.terminate()
        proc.wait(20)
    in_p50, in_p99 = in_process_plan(2000, args.method)

    by = {(p.route, p.phase): p for p in phases}
    health_lat, health_tp = by[(HEALTH, "latency")], by[(HEALTH, "throughput")]
    summary: dict = {
        "workers": args.workers,
        "method": args.method,
        "load_average_1min": round(os.getloadavg()[0], 2),
        "niceness": os.nice(0),
        "concurrency": args.concurrency,
        "phases": [asdict(p) for p in phases],
        "in_process_plan_ms": {"p50": round(in_p50, 3), "p99": round(in_p99, 3)},
    }
    for route in (PLAN_SAME, PLAN_NEW):
        lat, tp = by[(route, "latency")], by[(route, "throughput")]
        summary[route] = {
            "p50_ms": lat.p50_ms,
            "p99_ms": lat.p99_ms,
            "rps": tp.rps,
            "ratio_p50_to_healthz": round(lat.p50_ms / health_lat.p50_ms, 2),
            "ratio_rps_to_healthz": round(tp.rps / health_tp.rps, 2),
            "server_cpu_ms_per_request": tp.server_cpu_ms,
            # what the workers sustain with their cores to themselves (CPU-bound: cores / CPU per request)
            "capacity_rps": round(min(args.workers, os.cpu_count() or 1) * 1000 / max(tp.server_cpu_ms, 1e-6)),
            "target_p99_under_5ms": lat.p99_ms < 5.0,
            "target_1000_rps": tp.rps >= 1000.0,
        }
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    method = args.method or "the model's default (attributes)"
    print(f"packseq serve on 127.0.0.1, {args.workers} worker(s); /v1/plan with the 24 BoxED objects, method {method}")
    load = os.getloadavg()[0]
    print(
        f"  machine: {os.cpu_count()} cores, load average {load:.2f} at the end (other processes skew p99 and "
        f"req/s), niceness {os.nice(0)}"
    )
    print(f"  {PLAN_SAME}: the same body every time (answered from the server's cache after the first)")
    print(f"  {PLAN_NEW}: the 24 objects in a new order every request (never cached: a full plan each time)")
    header = f"{'route':<22} {'phase':<11} {'conn':>4} {'requests':>8} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8}"
    print(header + f" {'req/s':>8} {'cpu ms/req':>10}")
    for p in phases:
        print(
            f"{p.route:<22} {p.phase:<11} {p.concurrency:>4} {p.requests:>8} {p.p50_ms:>8.3f} {p.p99_ms:>8.3f} "
            f"{p.max_ms:>8.2f} {p.rps:>8.0f} {p.server_cpu_ms:>10.3f}"
        )
    print(f"baseline, in-process Planner.plan(24 objects): p50 {in_p50:.3f} ms, p99 {in_p99:.3f} ms")
    for route in (PLAN_SAME, PLAN_NEW):
        r = summary[route]
        print(
            f"{route}: p50 x{r['ratio_p50_to_healthz']} of /healthz, throughput x{r['ratio_rps_to_healthz']} of "
            f"/healthz; p99 {r['p99_ms']:.3f} ms ({'PASS' if r['target_p99_under_5ms'] else 'FAIL'} < 5 ms), "
            f"{r['rps']:.0f} req/s ({'PASS' if r['target_1000_rps'] else 'FAIL'} >= 1000); server CPU "
            f"{r['server_cpu_ms_per_request']:.3f} ms/request = {r['capacity_rps']} req/s on {args.workers} free cores"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
