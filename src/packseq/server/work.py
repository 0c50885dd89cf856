"""Where a request's heavy work runs: a thread pool whose jobs end when their client leaves.

A long computation on the event loop stalls every other connection of its worker (``/healthz`` p50 went
from 0.8 ms to 86 ms under 48-object plans), so :func:`run_heavy` runs it in a thread and meanwhile
watches the connection. When the client disconnects, or the server's graceful shutdown runs out and
cancels the request, the request ends at once and the job is stopped:

* a job that has not started yet is dropped;
* a running job marked ``interruptible`` (pure computation: plans, predictions, study reports) gets
  :class:`RequestCancelled` raised in its thread at its next bytecode (``PyThreadState_SetAsyncExc``; a
  C call in progress, such as one numpy operation, finishes first). Jobs that write a session store are
  not interrupted: they finish (in milliseconds) so a transaction is never cut in half.

The GIL still makes a computing thread and the event loop take turns; :func:`short_gil_turns` shortens a
turn from 5 ms to 1 ms in server processes so a probe waits at most about a millisecond for the loop, and
the pool's threads run at a lower scheduling priority than the loop's (Linux), so the loop gets a core first.
"""

from __future__ import annotations

import asyncio
import ctypes
import os
import sys
import threading
from collections.abc import Awaitable, Callable, MutableMapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

from packseq.server.errors import ClientDisconnected

__all__ = ["HEAVY_THREADS", "RequestCancelled", "WorkPool", "short_gil_turns"]

T = TypeVar("T")

HEAVY_THREADS = 2
"""Threads per worker process for heavy requests (more would only queue on the GIL)."""

HEAVY_NICE = 10
"""Niceness added to the heavy-request threads (Linux keeps it per thread): the event loop's thread, which
answers every light request, is then scheduled first whenever it has something to do."""

GIL_TURN_S = 0.001


class RequestCancelled(BaseException):
    """Raised inside a job's thread when its request was cancelled (a BaseException: ``except Exception``
    in the computation must not swallow it)."""


class _Job:
    """One call in a pool thread that :meth:`interrupt` can stop."""

    __slots__ = ("_args", "_cancelled", "_fn", "_interruptible", "_lock", "_thread")

    def __init__(self, fn: Callable[..., Any], args: tuple[Any, ...], interruptible: bool) -> None:
        self._fn = fn
        self._args = args
        self._interruptible = interruptible
        self._lock = threading.Lock()
        self._thread: int | None = None
        self._cancelled = False

    def __call__(self) -> Any:
        with self._lock:
            if self._cancelled:
                raise RequestCancelled
            self._thread = threading.get_ident()
        try:
            return self._fn(*self._args)
        finally:
            with self._lock:
                self._thread = None
            _checkpoint()  # an interrupt that came in just now is raised here, not in the pool's own code

    def interrupt(self) -> None:
        with self._lock:
            self._cancelled = True
            if self._thread is not None and self._interruptible:
                thread, exc = ctypes.c_ulong(self._thread), ctypes.py_object(RequestCancelled)
                ctypes.pythonapi.PyThreadState_SetAsyncExc(thread, exc)


def _checkpoint() -> None:
    """A Python call: CPython raises a pending asynchronous exception when a function starts."""


async def _until_disconnect(receive: Callable[[], Awaitable[MutableMapping[str, Any]]]) -> None:
    """Return when the client has gone (the request body was read already: only the disconnect is left)."""
    while (await receive())["type"] != "http.disconnect":
        pass


class WorkPool:
    """The heavy-request threads of one app (created on first use, so building an app starts no thread)."""

    def __init__(self, threads: int = HEAVY_THREADS) -> None:
        self.threads = threads
        self._pool: ThreadPoolExecutor | None = None
        self._lock = threading.Lock()

    def _executor(self) -> ThreadPoolExecutor:
        with self._lock:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(
                    self.threads, thread_name_prefix="packseq-heavy", initializer=_lower_priority
                )
            return self._pool

    async def run(
        self,
        fn: Callable[..., T],
        *args: Any,
        receive: Callable[[], Awaitable[MutableMapping[str, Any]]] | None = None,
        interruptible: bool = True,
    ) -> T:
        """``fn(*args)`` in a pool thread; raises :class:`ClientDisconnected` if ``receive`` says the client left."""
        job = _Job(fn, args, interruptible)
        future = asyncio.get_running_loop().run_in_executor(self._executor(), job)
        watcher = asyncio.ensure_future(_until_disconnect(receive)) if receive is not None else None
        try:
            if watcher is None:
                return await future
            done, _ = await asyncio.wait({future, watcher}, return_when=asyncio.FIRST_COMPLETED)
            if future in done:
                return future.result()
            raise ClientDisconnected("the client disconnected before the answer was ready; the work was stopped")
        except BaseException:
            future.cancel()
            job.interrupt()
            raise
        finally:
            if watcher is not None:
                watcher.cancel()

    def close(self) -> None:
        """Stop taking jobs (running ones finish or are interrupted by their requests' cancellation)."""
        with self._lock:
            if self._pool is not None:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None


def _lower_priority() -> None:
    """Lower this pool thread's scheduling priority (Linux: per thread; elsewhere it may be per process,
    so it is done only where the thread has an id of its own)."""
    if sys.platform != "linux":
        return
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + HEAVY_NICE))
    except OSError:
        pass


def short_gil_turns() -> None:
    """Let a computing thread hold the GIL for at most 1 ms at a time (CPython's default is 5 ms), so the
    event loop answers light requests promptly while heavy ones compute. For a server process only."""
    sys.setswitchinterval(GIL_TURN_S)
