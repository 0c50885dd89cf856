"""Planning sessions in Redis, so that several servers (behind one load balancer) share every episode.

The same interface, bounds and record as :class:`packseq.server.sessions.SessionStore`. Layout, under a
key prefix (``packseq:`` by default):

* ``session:{id}``: a hash with the record's fields (``objects``, ``options``, ``placed`` as JSON,
  ``created``, ``last_used``); Redis expires it after ``idle_s`` seconds without a request;
* ``sessions``: a sorted set of the ids, scored by when each expires, for the ``max_sessions`` limit;
* ``lock:{id}``: held while one server applies a placement (``SET NX PX``, released only by its owner).

Every change is one Lua script, so it is atomic. An update holds the session's lock while the caller
decides on a placement, and its write is guarded by the version it read (the number of placements): if
the lock ran out and another server wrote in between, nothing is written and the request fails with a
503 to retry; a placement is never lost or applied to a state it was not checked against. Redis being
unreachable (down, restarting, loading its data) is a 503 ``sessions_unavailable`` naming the URL.
Timestamps come from Redis's own clock, so servers whose clocks disagree still agree on expiry.
"""

from __future__ import annotations

import contextlib
import secrets
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from functools import wraps
from typing import Any, TypeVar
from urllib.parse import urlsplit, urlunsplit

import orjson

from packseq.errors import InputError
from packseq.server.errors import SessionConflict, SessionLimitError, SessionNotFound, SessionStoreUnavailable
from packseq.server.sessions import SessionRecord, _entry, _Update

__all__ = ["RedisSessionStore", "open_store", "shown_url"]


T = TypeVar("T")

LOCK_MS = 10_000
"""How long a placement may hold a session's lock before another server may take it."""

LOCK_WAIT_S = 15.0
"""How long a placement waits for the lock (another server's placement on the same session)."""


_NOW = "local t = redis.call('TIME'); local now = tonumber(t[1]) + tonumber(t[2]) / 1e6\n"

# KEYS: session key, index; ARGV: id, objects, options, idle_ms, max_sessions
_CREATE = (
    _NOW
    + """
redis.call('ZREMRANGEBYSCORE', KEYS[2], '-inf', now)
if redis.call('ZCARD', KEYS[2]) >= tonumber(ARGV[5]) then return {0} end
redis.call('HSET', KEYS[1], 'objects', ARGV[2], 'options', ARGV[3], 'placed', '[]', 'created', now, 'last_used', now)
redis.call('PEXPIRE', KEYS[1], ARGV[4])
redis.call('ZADD', KEYS[2], now + tonumber(ARGV[4]) / 1000, ARGV[1])
return {1, tostring(now)}
"""
)

# KEYS: session key, index; ARGV: id, idle_ms, touch (1/0)
_READ = (
    _NOW
    + """
local v = redis.call('HMGET', KEYS[1], 'objects', 'options', 'placed', 'created', 'last_used')
if not v[1] then redis.call('ZREM', KEYS[2], ARGV[1]); return false end
if ARGV[3] == '1' then
  redis.call('HSET', KEYS[1], 'last_used', now)
  redis.call('PEXPIRE', KEYS[1], ARGV[2])
  redis.call('ZADD', KEYS[2], now + tonumber(ARGV[2]) / 1000, ARGV[1])
  v[5] = tostring(now)
end
return v
"""
)

# KEYS: session key, index, lock; ARGV: id, idle_ms, expected placements, new placed JSON, lock token
_COMMIT = (
    _NOW
    + """
local placed = redis.call('HGET', KEYS[1], 'placed')
if not placed then return {0} end
if #cjson.decode(placed) ~= tonumber(ARGV[3]) then return {-1} end
redis.call('HSET', KEYS[1], 'placed', ARGV[4], 'last_used', now)
redis.call('PEXPIRE', KEYS[1], ARGV[2])
redis.call('ZADD', KEYS[2], now + tonumber(ARGV[2]) / 1000, ARGV[1])
if redis.call('GET', KEYS[3]) == ARGV[5] then redis.call('DEL', KEYS[3]) end
return {1, tostring(now)}
"""
)

_UNLOCK = "if redis.call('GET', KEYS[1]) == ARGV[1] then return redis.call('DEL', KEYS[1]) end return 0"

# KEYS: session key, index; ARGV: id
_DELETE = "redis.call('ZREM', KEYS[2], ARGV[1]); return redis.call('DEL', KEYS[1])"

_PURGE = _NOW + "return redis.call('ZREMRANGEBYSCORE', KEYS[1], '-inf', now)"
_LIVE = _NOW + "return redis.call('ZCOUNT', KEYS[1], '(' .. now, '+inf')"


def shown_url(url: str) -> str:
    """``url`` without its password, for messages and logs."""
    parts = urlsplit(url)
    if parts.password is None:
        return url
    netloc = f"{parts.username or ''}:***@{parts.hostname}" + (f":{parts.port}" if parts.port else "")
    return urlunsplit(parts._replace(netloc=netloc))


def _guarded(method: Callable[..., T]) -> Callable[..., T]:
    """Turn Redis connection failures into :class:`SessionStoreUnavailable` (a 503, never a 500)."""

    @wraps(method)
    def wrapper(self: RedisSessionStore, *args: Any, **kwargs: Any) -> T:
        import redis

        try:
            return method(self, *args, **kwargs)
        except (redis.ConnectionError, redis.TimeoutError, redis.BusyLoadingError) as exc:
            raise self.unavailable(exc) from None
        except redis.ResponseError as exc:
            if "LOADING" in str(exc) or "MASTERDOWN" in str(exc):
                raise self.unavailable(exc) from None
            raise

    return wrapper


class RedisSessionStore:
    """Bounded, expiring session records in Redis, shared by every server that names the same URL."""

    def __init__(self, url: str, *, max_sessions: int = 1000, idle_s: float = 900.0, prefix: str = "packseq:") -> None:
        try:
            import redis
        except ImportError:
            raise InputError("--sessions redis://... needs the Redis client: pip install 'packseq[redis]'") from None
        self.url = url
        self.path = None  # the SQLite store's file; a Redis store has none
        self.max_sessions = max_sessions
        self.idle_s = idle_s
        self._idle_ms = max(1, round(idle_s * 1000))
        self._prefix = prefix
        self._index = prefix + "sessions"
        try:
            self._redis = redis.Redis.from_url(
                url, socket_connect_timeout=2.0, socket_timeout=5.0, health_check_interval=15
            )
        except ValueError as exc:
            message = f"--sessions {shown_url(url)}: not a Redis URL ({exc}); expected redis://HOST:6379/0"
            raise InputError(message) from None
        self._create = self._redis.register_script(_CREATE)
        self._read = self._redis.register_script(_READ)
        self._commit = self._redis.register_script(_COMMIT)
        self._unlock = self._redis.register_script(_UNLOCK)
        self._delete = self._redis.register_script(_DELETE)
        self._purge = self._redis.register_script(_PURGE)
        self._live = self._redis.register_script(_LIVE)

    def __repr__(self) -> str:
        return f"RedisSessionStore({shown_url(self.url)}, max_sessions={self.max_sessions}, idle_s={self.idle_s})"

    def unavailable(self, exc: BaseException) -> SessionStoreUnavailable:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return SessionStoreUnavailable(
            f"the session store {shown_url(self.url)} is unavailable ({reason}); retry in a moment"
        )

    def _key(self, session_id: str) -> str:
        return f"{self._prefix}session:{session_id}"

    @_guarded
    def ping(self) -> None:
        """Check the connection (``packseq serve`` does, before it starts)."""
        self._redis.ping()

    def close(self) -> None:
        self._redis.close()

    @_guarded
    def create(self, objects: Sequence[str], options: dict[str, Any]) -> SessionRecord:
        """Store a new session; raises :class:`SessionLimitError` when the store is full."""
        session_id = secrets.token_urlsafe(12)
        objects_json, options_json = orjson.dumps(list(objects)), orjson.dumps(dict(options))
        result = self._create(
            keys=[self._key(session_id), self._index],
            args=[session_id, objects_json, options_json, self._idle_ms, self.max_sessions],
        )
        if int(result[0]) == 0:
            raise SessionLimitError(
                f"too many open sessions (limit {self.max_sessions}); delete finished sessions with "
                f"DELETE /v1/sessions/{{id}} or wait: unused sessions expire after {self.idle_s:g} s",
                self.max_sessions,
            )
        now = float(result[1])
        return SessionRecord(session_id, tuple(objects), dict(options), (), now, now)

    def _record(self, session_id: str, *, touch: bool) -> SessionRecord:
        values = self._read(keys=[self._key(session_id), self._index], args=[session_id, self._idle_ms, int(touch)])
        if not values:
            raise SessionNotFound(
                f"unknown session {session_id!r}: it never existed, was deleted, or expired "
                f"(sessions expire after {self.idle_s:g} s without a request)",
                session_id,
            )
        objects, options, placed, created, last_used = values
        return SessionRecord(
            session_id,
            tuple(orjson.loads(objects)),
            orjson.loads(options),
            tuple(_entry(e) for e in orjson.loads(placed)),
            float(created),
            float(last_used),
        )

    @_guarded
    def get(self, session_id: str) -> SessionRecord:
        """The session's record (and mark it used); raises :class:`SessionNotFound`."""
        return self._record(session_id, touch=True)

    @contextmanager
    def update(self, session_id: str) -> Iterator[_Update]:
        """Read a session under its lock, let the caller decide on a placement, and write it if unchanged.

        If the block raises, nothing is written (not even the last-used time).
        """
        token = self._lock(session_id)
        try:
            pending = _Update(self._guard(self._record, session_id, touch=False))
            yield pending
            version = pending.record.version
            placed = list(pending.record.placed) + list(pending.added)
            result = self._guard(
                self._commit,
                keys=[self._key(session_id), self._index, self._lock_key(session_id)],
                args=[session_id, self._idle_ms, version, orjson.dumps(placed), token],
            )
            if int(result[0]) == 0:
                raise SessionNotFound(f"session {session_id!r} expired or was deleted during the update", session_id)
            if int(result[0]) < 0:
                raise SessionConflict(
                    f"session {session_id!r} changed while this placement was decided (another server took "
                    "over an expired lock); nothing was written: retry the request",
                    session_id,
                )
            pending.record = SessionRecord(
                session_id,
                pending.record.objects,
                pending.record.options,
                tuple(_entry(e) for e in placed),
                pending.record.created,
                float(result[1]),
            )
            pending.added = []
        finally:
            self._release(session_id, token)

    def _lock_key(self, session_id: str) -> str:
        return f"{self._prefix}lock:{session_id}"

    def _guard(self, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        return _guarded(lambda _self: fn(*args, **kwargs))(self)

    def _lock(self, session_id: str) -> str:
        token = uuid.uuid4().hex
        deadline = time.monotonic() + LOCK_WAIT_S
        pause = 0.002
        key = self._lock_key(session_id)
        while not self._guard(self._redis.set, key, token, nx=True, px=LOCK_MS):
            if time.monotonic() > deadline:
                raise SessionConflict(
                    f"session {session_id!r} is busy: another placement on it has not finished within "
                    f"{LOCK_WAIT_S:g} s; retry the request",
                    session_id,
                )
            time.sleep(pause)
            pause = min(pause * 2, 0.05)
        return token

    def _release(self, session_id: str, token: str) -> None:
        import redis

        with contextlib.suppress(redis.RedisError):  # the lock expires by itself
            self._unlock(keys=[self._lock_key(session_id)], args=[token])

    @_guarded
    def delete(self, session_id: str) -> None:
        """Remove a session; raises :class:`SessionNotFound` if there is none (or it had expired)."""
        if not int(self._delete(keys=[self._key(session_id), self._index], args=[session_id])):
            raise SessionNotFound(
                f"unknown session {session_id!r}: it never existed, was deleted, or expired "
                f"(sessions expire after {self.idle_s:g} s without a request)",
                session_id,
            )

    @_guarded
    def purge(self) -> int:
        """Forget expired sessions in the index (Redis has already dropped their records); returns how many."""
        return int(self._purge(keys=[self._index]))

    @_guarded
    def __len__(self) -> int:
        """Live (unexpired) sessions."""
        return int(self._live(keys=[self._index]))


def open_store(settings: Any) -> Any:
    """The session store ``settings`` ask for: Redis for ``sessions_url``, else SQLite (memory or a file)."""
    from packseq.server.sessions import SessionStore

    url = getattr(settings, "sessions_url", None)
    if url:
        if not url.startswith(("redis://", "rediss://", "unix://")):
            raise InputError(f"--sessions {shown_url(url)}: expected redis://HOST:6379/0 (or rediss://, unix://)")
        return RedisSessionStore(url, max_sessions=settings.max_sessions, idle_s=settings.session_idle_s)
    return SessionStore(settings.session_db, max_sessions=settings.max_sessions, idle_s=settings.session_idle_s)
