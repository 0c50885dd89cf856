"""The work pool: a cancelled request's job stops, and interrupts never break the pool's threads."""

from __future__ import annotations

import asyncio
import contextlib
import random
import threading
import time

from packseq.server.work import RequestCancelled, WorkPool


def spin(seconds: float, done: threading.Event | None = None) -> int:
    """Pure-Python work for ``seconds``; sets ``done`` however it ends."""
    end = time.perf_counter() + seconds
    n = 0
    try:
        while time.perf_counter() < end:
            n += 1
        return n
    finally:
        if done is not None:
            done.set()


def test_a_cancelled_job_stops_in_its_thread() -> None:
    pool = WorkPool(threads=1)
    done = threading.Event()

    async def main() -> float:
        task = asyncio.ensure_future(pool.run(spin, 30.0, done, interruptible=True))
        await asyncio.sleep(0.2)
        t0 = time.monotonic()
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
        await asyncio.get_running_loop().run_in_executor(None, done.wait, 10.0)
        return time.monotonic() - t0

    try:
        assert asyncio.run(main()) < 2.0 and done.is_set()
    finally:
        pool.close()


def test_a_job_that_writes_is_left_to_finish() -> None:
    pool = WorkPool(threads=1)
    done = threading.Event()

    async def main() -> None:
        task = asyncio.ensure_future(pool.run(spin, 0.5, done, interruptible=False))
        await asyncio.sleep(0.1)
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
        assert not done.is_set()  # the request ended at once; the job goes on
        await asyncio.get_running_loop().run_in_executor(None, done.wait, 10.0)

    try:
        asyncio.run(main())
        assert done.is_set()
    finally:
        pool.close()


def test_interrupts_at_any_moment_leave_every_thread_working() -> None:
    pool = WorkPool(threads=2)
    rng = random.Random(0)

    async def main() -> list[int]:
        for _ in range(300):  # cancel at random points: before, during and just after each job
            task = asyncio.ensure_future(pool.run(spin, rng.random() * 0.004, interruptible=True))
            await asyncio.sleep(rng.random() * 0.004)
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, RequestCancelled):
                await task
        return await asyncio.wait_for(asyncio.gather(*(pool.run(spin, 0.01) for _ in range(4))), 10)

    try:
        assert len(asyncio.run(main())) == 4
        threads = pool._executor()._threads  # this pool's (other tests' apps have pools of their own)
        assert len(threads) == 2 and all(t.is_alive() for t in threads)
    finally:
        pool.close()
