"""Server settings: one frozen dataclass, built by the CLI or from ``PACKSEQ_*`` environment variables.

Multi-worker uvicorn imports the app by name in each worker process, so everything a worker needs to
build its app travels through the environment (:meth:`Settings.to_env` / :meth:`Settings.from_env`).
"""

from __future__ import annotations

import ipaddress
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from packseq.errors import InputError

__all__ = ["Settings", "is_loopback"]

ENV_PREFIX = "PACKSEQ_"
LOOPBACK_NAMES = frozenset({"localhost", "localhost.localdomain", "ip6-localhost"})


@dataclass(frozen=True)
class Settings:
    """What one server instance is allowed to do."""

    # the model file to serve; None = the default model shipped in the package
    model: Path | None = None
    # where to listen (used by ``packseq serve``; the app itself does not bind)
    host: str = "127.0.0.1"
    port: int = 8000
    # uvicorn worker processes; >1 needs a shared session database (``session_db``)
    workers: int = 1
    # bearer token every /v1 route requires; None = no authentication (fine on loopback only)
    token: str | None = None
    # longest object list a request may carry
    max_objects: int = 200
    # largest request body in bytes
    max_body_bytes: int = 256 * 1024
    # open planning sessions at once, over all workers
    max_sessions: int = 1000
    # a session unused for this many seconds is expired
    session_idle_s: float = 900.0
    # SQLite file that holds sessions; None = in this process's memory (one worker only)
    session_db: Path | None = None
    # Redis URL for sessions shared by several servers (redis://HOST:6379/0); None = SQLite (session_db)
    sessions_url: str | None = None
    # the study database whose router is mounted under /v1/studies, /v1/trials and /study; None = no study
    study_db: Path | None = None
    # open sessions one client (address) may hold; at most max_sessions
    max_sessions_per_client: int = 100
    # when the store is full, a session unused for this many seconds is reclaimed (oldest first) for a new one
    session_reclaim_s: float = 60.0
    # limits before the app (packseq.server.protocol): request line + headers, and the seconds they may take
    max_header_bytes: int = 16 * 1024
    header_timeout_s: float = 10.0
    # a kept-alive connection idle this long between requests is closed
    keep_alive_s: float = 5.0
    # connections (and requests in progress) per worker process
    limit_concurrency: int = 1000
    # after SIGTERM, requests still running after this many seconds are cancelled
    graceful_timeout_s: float = 10.0

    def __post_init__(self) -> None:
        if not 0 < self.port < 65536:
            raise InputError(f"port must be between 1 and 65535, got {self.port}")
        if self.workers < 1:
            raise InputError(f"workers must be at least 1, got {self.workers}")
        if self.max_objects < 1:
            raise InputError(f"max_objects must be at least 1, got {self.max_objects}")
        if self.max_body_bytes < 1024:
            raise InputError(f"max_body_bytes must be at least 1024, got {self.max_body_bytes}")
        if self.max_sessions < 1:
            raise InputError(f"max_sessions must be at least 1, got {self.max_sessions}")
        if not self.session_idle_s > 0:
            raise InputError(f"session_idle_s must be positive, got {self.session_idle_s}")
        if self.max_sessions_per_client < 1:
            raise InputError(f"max_sessions_per_client must be at least 1, got {self.max_sessions_per_client}")
        for name in ("session_reclaim_s", "header_timeout_s", "keep_alive_s", "graceful_timeout_s"):
            value = getattr(self, name)
            if not 0 < value < float("inf"):
                raise InputError(f"{name} must be a positive number of seconds, got {value}")
        if self.max_header_bytes < 1024:
            raise InputError(f"max_header_bytes must be at least 1024, got {self.max_header_bytes}")
        if self.limit_concurrency < 1:
            raise InputError(f"limit_concurrency must be at least 1, got {self.limit_concurrency}")
        if self.token is not None and not self.token.strip():
            raise InputError("token must not be empty (leave it unset to disable authentication)")
        if self.workers > 1 and self.session_db is None and self.sessions_url is None:
            raise InputError(
                f"workers={self.workers} needs session_db: sessions must be shared between worker processes"
            )

    @property
    def loopback(self) -> bool:
        """Whether ``host`` only accepts connections from this machine."""
        return is_loopback(self.host)

    def with_(self, **changes: Any) -> Settings:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_env(self) -> dict[str, str]:
        """``PACKSEQ_*`` variables that :meth:`from_env` turns back into these settings."""
        env: dict[str, str] = {}
        for name, value in asdict(self).items():
            key = ENV_PREFIX + name.upper()
            env[key] = "" if value is None else str(value)
        return env

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Settings:
        """Settings from ``PACKSEQ_*`` variables; unset or empty ones keep their defaults."""
        environ = os.environ if environ is None else environ
        values: dict[str, Any] = {}
        for f in fields(cls):
            raw = environ.get(ENV_PREFIX + f.name.upper())
            if raw is None or raw == "":
                continue
            values[f.name] = _parse(f.name, raw, _default_type(f.name))
        return cls(**values)


def _default_type(name: str) -> type:
    default = getattr(Settings, name, None)
    if name in {"model", "session_db", "study_db"}:
        return Path
    if name in ("token", "sessions_url"):
        return str
    return type(default)


def _parse(name: str, raw: str, kind: type) -> Any:
    try:
        return kind(raw)
    except ValueError:
        variable = f"{ENV_PREFIX}{name.upper()}"
        raise InputError(f"environment variable {variable}={raw!r} is not a valid {kind.__name__}") from None


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and localhost names; False for 0.0.0.0, :: and real interfaces."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False
