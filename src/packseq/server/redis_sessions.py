"""Planning sessions in Redis, so that several servers (behind one load balancer) share every episode.

The same interface, bounds and record as :class:`packseq.server.sessions.SessionStore`. Layout, under a
key prefix (``packseq:`` by default):

* ``session:{id}``: a hash with the record's fields (``objects``, ``options``, ``placed`` as JSON,
  ``created``, ``last_used``); Redis expires it after ``idle_s`` seconds without a request;
* ``sessions``: a sorted set of the ids, scored by when each expires, for the ``max_sessions`` limit;
* ``lock:{id}``: held while one server applies a placement (``SET NX PX``, released only by its owner);
* ``client:{address}``: a sorted set of the ids one client created, for ``max_per_client`` (ids whose session
  is gone are dropped from it when that client creates its next session; the set expires after a day, or
  ``idle_s`` if longer, without a new session).

A full store reclaims, for a new session, the sessions unused longest if unused for ``reclaim_s`` at least
(as the SQLite store does). The scripts touch the per-client keys they compute, so they need a single
Redis (or one cluster slot per prefix), as the rest of this layout does.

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
from packseq.server.errors import SessionConflict, SessionNotFound, SessionStoreUnavailable
from packseq.server.sessions import SessionRecord, _entry, _Update, client_limit_error, total_limit_error

__all__ = ["RedisSessionStore", "open_store", "shown_url"]


T = TypeVar("T")

LOCK_MS = 10_000
"""How long a placement may hold a session's lock before another server may take it."""

LOCK_WAIT_S = 15.0
"""How long a placement waits for the lock (another server's placement on the same session)."""


_NOW = "local t = redis.call('TIME'); local now = tonumber(t[1]) + tonumber(t[2]) / 1e6\n"

# KEYS: session key, index, client's set; ARGV: id, objects, options, idle_ms, max_sessions, client,
# max_per_client, reclaim_s (negative: never), key prefix. Returns {1, now}, {0} (store full), {-1} (client's limit)
_CREATE = (
    _NOW
    + """
redis.call('ZREMRANGEBYSCORE', KEYS[2], '-inf', now)
local idle = tonumber(ARGV[4]) / 1000
if ARGV[6] ~= '' then
  for _, member in ipairs(redis.call('ZRANGE', KEYS[3], 0, -1)) do
    if not redis.call('ZSCORE', KEYS[2], member) then redis.call('ZREM', KEYS[3], member) end
  end
  if redis.call('ZCARD', KEYS[3]) >= tonumber(ARGV[7]) then return {-1} end
end
local total = redis.call('ZCARD', KEYS[2])
local reclaim = tonumber(ARGV[8])
if total >= tonumber(ARGV[5]) and reclaim >= 0 then
  -- an index score is last_used + idle: unused for at least reclaim <=> score <= now + idle - reclaim
  local oldest = redis.call('ZRANGEBYSCORE', KEYS[2], '-inf', now + idle - reclaim, 'LIMIT', 0,
    total - tonumber(ARGV[5]) + 1)
  for _, victim in ipairs(oldest) do
    local key = ARGV[9] .. 'session:' .. victim
    local owner = redis.call('HGET', key, 'client')
    if owner and owner ~= '' then redis.call('ZREM', ARGV[9] .. 'client:' .. owner, victim) end
    redis.call('DEL', key)
    redis.call('ZREM', KEYS[2], victim)
  end
  total = redis.call('ZCARD', KEYS[2])
end
if total >= tonumber(ARGV[5]) then return {0} end
redis.call('HSET', KEYS[1], 'objects', ARGV[2], 'options', ARGV[3], 'placed', '[]', 'created', now, 'last_used', now,
  'client', ARGV[6])
redis.call('PEXPIRE', KEYS[1], ARGV[4])
redis.call('ZADD', KEYS[2], now + idle, ARGV[1])
if ARGV[6] ~= '' then
  redis.call('ZADD', KEYS[3], now, ARGV[1])
  redis.call('PEXPIRE', KEYS[3], math.max(tonumber(ARGV[4]), 86400000))
end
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

# KEYS: session key, index; ARGV: id, key prefix
_DELETE = """
local owner = redis.call('HGET', KEYS[1], 'client')
if owner and owner ~= '' then redis.call('ZREM', ARGV[2] .. 'client:' .. owner, ARGV[1]) end
redis.call('ZREM', KEYS[2], ARGV[1])
return redis.call('DEL', KEYS[1])
"""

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

    def __init__(
        self,
        url: str,
        *,
        max_sessions: int = 1000,
        idle_s: float = 900.0,
        max_per_client: int | None = None,
        reclaim_s: float | None = None,
        prefix: str = "packseq:",
    ) -> None:
        try:
            import redis
        except ImportError:
            raise InputError("--sessions redis://... needs the Redis client: pip install 'packseq[redis]'") from None
        self.url = url
        self.path = None  # the SQLite store's file; a Redis store has none
        self.max_sessions = max_sessions
        self.idle_s = idle_s
        self.max_per_client = max_sessions if max_per_client is None else min(max_per_client, max_sessions)
        self.reclaim_s = reclaim_s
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
    def create(self, objects: Sequence[str], options: dict[str, Any], client: str = "") -> SessionRecord:
        """Store a new session for ``client`` (an address; "" = not counted per client); raises
        :class:`SessionLimitError` when the client holds its limit, or the store is full of sessions in use."""
        session_id = secrets.token_urlsafe(12)
        objects_json, options_json = orjson.dumps(list(objects)), orjson.dumps(dict(options))
        reclaim = -1.0 if self.reclaim_s is None else self.reclaim_s
        result = self._create(
            keys=[self._key(session_id), self._index, f"{self._prefix}client:{client}"],
            args=[
                session_id,
                objects_json,
                options_json,
                self._idle_ms,
                self.max_sessions,
                client if self.max_per_client < self.max_sessions else "",  # else the total's limit says it all
                self.max_per_client,
                reclaim,
                self._prefix,
            ],
        )
        if int(result[0]) < 0:
            raise client_limit_error(client, self.max_per_client, self.idle_s)
        if int(result[0]) == 0:
            raise total_limit_error(self.max_sessions, self.idle_s, self.reclaim_s)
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
        if not int(self._delete(keys=[self._key(session_id), self._index], args=[session_id, self._prefix])):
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
    limits = {
        "max_sessions": settings.max_sessions,
        "idle_s": settings.session_idle_s,
        "max_per_client": getattr(settings, "max_sessions_per_client", None),
        "reclaim_s": getattr(settings, "session_reclaim_s", None),
    }
    if url:
        if not url.startswith(("redis://", "rediss://", "unix://")):
            raise InputError(f"--sessions {shown_url(url)}: expected redis://HOST:6379/0 (or rediss://, unix://)")
        return RedisSessionStore(url, **limits)
    return SessionStore(settings.session_db, **limits)
