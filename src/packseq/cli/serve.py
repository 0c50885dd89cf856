"""``packseq serve``: the prediction service under uvicorn.

    packseq serve                                   # default model, http://127.0.0.1:8000
    packseq serve --model model.json --workers 2 --token "$(openssl rand -hex 16)"
    PACKSEQ_TOKEN=s3cret packseq serve --host 0.0.0.0 --study study.sqlite

One worker serves the app built in this process. With ``--workers N`` uvicorn starts N processes that each
build the app from ``PACKSEQ_*`` environment variables, and the planning sessions live in a SQLite file
that all of them share (a temporary one, removed on exit, unless ``--session-db`` names one).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

import typer

from packseq.cli import _validate as v
from packseq.cli._output import err_console

__all__ = ["check_can_listen", "raise_open_file_limit", "register", "serve"]

MAX_WORKERS = 256
MAX_OBJECTS = 100_000
MAX_SESSIONS = 10_000_000
MAX_SESSION_IDLE_S = 366 * 86_400.0  # a year
MAX_HEADER_BYTES = 1024 * 1024
MAX_TIMEOUT_S = 3600.0
MAX_CONCURRENCY = 1_000_000
LOG_LEVELS = ("critical", "error", "warning", "info", "debug", "trace")


def register(app: typer.Typer) -> None:
    """Add this module's commands to the root app."""
    app.command("serve")(serve)


def serve(
    model: Path | None = typer.Option(None, "--model", "-m", help="Model file to serve (default: the shipped model)."),
    host: str = typer.Option("127.0.0.1", help="Interface to listen on; 0.0.0.0 exposes the service to the network."),
    port: int = typer.Option(8000, help="TCP port."),
    workers: int = typer.Option(
        1, help="Worker processes (sessions are shared between them).", callback=v.integer(high=MAX_WORKERS)
    ),
    token: str | None = typer.Option(
        None, envvar="PACKSEQ_TOKEN", help="Require 'Authorization: Bearer <token>' on /v1 routes [env PACKSEQ_TOKEN]."
    ),
    study: Path | None = typer.Option(
        None,
        "--study",
        help="Study database: also serve the study routes and page.",
        callback=v.sqlite_file(output=False),
    ),
    max_objects: int = typer.Option(
        200, help="Longest object list a request may carry.", callback=v.integer(high=MAX_OBJECTS)
    ),
    max_sessions: int = typer.Option(
        1000, help="Open planning sessions at once.", callback=v.integer(high=MAX_SESSIONS)
    ),
    session_idle: float = typer.Option(
        900.0,
        "--session-idle",
        help="Seconds after which an unused session expires.",
        callback=v.number(0.0, MAX_SESSION_IDLE_S, low_open=True),
    ),
    session_db: Path | None = typer.Option(
        None,
        help="SQLite file for sessions (kept across restarts); default: memory, or a temp file with --workers.",
        callback=v.sqlite_file(output=True),
    ),
    log_level: str = typer.Option(
        "warning", help="uvicorn log level (critical, error, warning, info, debug).", callback=v.choice(*LOG_LEVELS)
    ),
    sessions: str | None = typer.Option(
        None, "--sessions", metavar="URL", help="Redis for sessions shared by several servers: redis://HOST:6379/0."
    ),
    access_log: bool = typer.Option(False, "--access-log/--no-access-log", help="Log every request."),
    max_sessions_per_client: int = typer.Option(
        100,
        help="Open sessions one client address may hold (at most --max-sessions).",
        callback=v.integer(1, MAX_SESSIONS),
    ),
    session_reclaim: float = typer.Option(
        60.0,
        "--session-reclaim",
        help="When --max-sessions is reached, sessions unused this many seconds are reclaimed, oldest first.",
        callback=v.number(0.0, MAX_SESSION_IDLE_S, low_open=True),
    ),
    max_header_bytes: int = typer.Option(
        16 * 1024,
        help="Largest request line + headers in bytes; beyond it 431 and close.",
        callback=v.integer(1024, MAX_HEADER_BYTES),
    ),
    header_timeout: float = typer.Option(
        10.0,
        "--header-timeout",
        help="Seconds a client may take to send its request (line, headers, body); then 408 and close.",
        callback=v.number(0.0, MAX_TIMEOUT_S, low_open=True),
    ),
    keep_alive_timeout: float = typer.Option(
        5.0,
        "--keep-alive-timeout",
        help="Seconds a kept-alive connection may stay idle between requests.",
        callback=v.number(0.0, MAX_TIMEOUT_S, low_open=True),
    ),
    limit_concurrency: int = typer.Option(
        1000,
        help="Connections per worker; a new one first sheds the longest-idle, else gets 503.",
        callback=v.integer(1, MAX_CONCURRENCY),
    ),
    graceful_timeout: float = typer.Option(
        10.0,
        "--graceful-timeout",
        help="After SIGTERM or Ctrl+C, seconds running requests get to finish before they are cancelled.",
        callback=v.number(0.0, MAX_TIMEOUT_S, low_open=True),
    ),
) -> None:
    """Serve predictions and planning sessions over HTTP (JSON; schema at /openapi.json, docs at /docs)."""
    from packseq._extras import require

    uvicorn = require("serve", "uvicorn", feature="packseq serve")
    require("serve", "fastapi", feature="packseq serve")
    require("serve", "httptools", feature="packseq serve")
    from packseq.errors import InputError
    from packseq.modelfile import load_model
    from packseq.server.app import create_app, freeze_startup_objects, single_threaded_blas
    from packseq.server.settings import Settings
    from packseq.server.work import short_gil_turns

    if token is None and os.environ.get("PACKSEQ_TOKEN") is not None and not os.environ["PACKSEQ_TOKEN"].strip():
        # click reads an empty variable as unset, which would serve without authentication
        raise InputError("PACKSEQ_TOKEN is set but empty: give it a token, or unset it to serve without one")
    if study is not None and not study.exists():
        raise InputError(f"--study {study}: no such study database (create one with 'packseq study')")
    if study is not None:
        from packseq.study.store import StudyStore

        StudyStore(study)  # a file that is not a study fails here, before the banner
    temp_dir: str | None = None
    if sessions is not None and session_db is not None:
        raise InputError("--sessions and --session-db both name a session store; give one")
    if workers > 1 and session_db is None and sessions is None:
        temp_dir = tempfile.mkdtemp(prefix="packseq-serve-")
        session_db = Path(temp_dir) / "sessions.sqlite"
    try:
        settings = Settings(
            model=model,
            host=host,
            port=port,
            workers=workers,
            token=token,
            max_objects=max_objects,
            max_sessions=max_sessions,
            session_idle_s=session_idle,
            session_db=session_db,
            study_db=study,
            sessions_url=sessions,
            max_sessions_per_client=min(max_sessions_per_client, max_sessions),
            session_reclaim_s=session_reclaim,
            max_header_bytes=max_header_bytes,
            header_timeout_s=header_timeout,
            keep_alive_s=keep_alive_timeout,
            limit_concurrency=limit_concurrency,
            graceful_timeout_s=graceful_timeout,
        )
        if sessions is not None:
            _check_sessions(settings)
        loaded = load_model(model)  # fail here, once, on a bad model file, not in every worker
        check_can_listen(host, port)  # before the banner, so a busy port is one error line, not a banner and a log
        files = raise_open_file_limit()
        _announce(settings, loaded, files)
        if workers == 1:
            app = create_app(loaded, settings=settings)
            single_threaded_blas()
            short_gil_turns()
            freeze_startup_objects()
            _run(uvicorn, app, settings, log_level=log_level, access_log=access_log)
        else:
            os.environ.update(settings.to_env())
            factory = "packseq.server.app:create_app_from_env"
            _run(uvicorn, factory, settings, log_level=log_level, access_log=access_log)
    finally:
        if temp_dir is not None:
            shutil.rmtree(temp_dir, ignore_errors=True)


def _run(uvicorn: Any, app: Any, settings: Any, *, log_level: str, access_log: bool) -> None:
    """uvicorn.run with the connection guard of :mod:`packseq.server.protocol` as the HTTP protocol.

    The limits travel on the ``Config`` object, which uvicorn pickles into each worker process.
    """
    from uvicorn.supervisors import Multiprocess

    from packseq.server.protocol import ConnectionLimits, GuardedHttpToolsProtocol

    config = uvicorn.Config(
        app,
        host=settings.host,
        port=settings.port,
        workers=settings.workers,
        factory=isinstance(app, str),
        log_level=log_level,
        access_log=access_log,
        http=GuardedHttpToolsProtocol,
        ws="none",
        timeout_keep_alive=settings.keep_alive_s,
        timeout_graceful_shutdown=settings.graceful_timeout_s,
        limit_concurrency=settings.limit_concurrency,
    )
    config.packseq_limits = ConnectionLimits(  # read by GuardedHttpToolsProtocol in each worker
        max_header_bytes=settings.max_header_bytes,
        header_timeout_s=settings.header_timeout_s,
        limit_concurrency=settings.limit_concurrency,
    )
    server = uvicorn.Server(config)
    if settings.workers > 1:
        Multiprocess(config, sockets=[config.bind_socket()]).run()
        return
    server.run()
    if not server.started:
        raise SystemExit(3)  # uvicorn's own start-up failure code; it has logged why


def raise_open_file_limit() -> int:
    """Raise this process's soft limit on open files to its hard limit (the workers inherit it).

    Every connection is a file descriptor; a soft limit of 1,024 (a common default) is what 19,995 slow
    connections ran into. Returns the soft limit now in force.
    """
    try:
        import resource
    except ImportError:  # not on this platform (Windows)
        return -1
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    target = hard if hard != resource.RLIM_INFINITY else max(soft, 1 << 20)
    if soft == resource.RLIM_INFINITY or (target != resource.RLIM_INFINITY and soft >= target):
        return int(soft)
    try:
        resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))
    except (ValueError, OSError):  # e.g. a hard limit above the kernel's nr_open
        return int(soft)
    return int(target)


def _check_sessions(settings: object) -> None:
    """Reach the shared session store once before serving, so a wrong URL is one error line."""
    from packseq.errors import InputError
    from packseq.server.redis_sessions import SessionStoreUnavailable, open_store

    store = open_store(settings)
    try:
        store.ping()
    except SessionStoreUnavailable as exc:
        raise InputError(f"--sessions: {exc}".replace("; retry in a moment", "; expected a running Redis")) from None
    finally:
        store.close()


def check_can_listen(host: str, port: int) -> None:
    """Bind ``host:port`` the way uvicorn will (SO_REUSEADDR) and release it; raise one clear error if it can't."""
    import socket

    from packseq.errors import InputError

    shown = f"[{host}]" if ":" in host else host
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    try:
        with socket.socket(family, socket.SOCK_STREAM) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind((host.strip("[]"), port))
    except socket.gaierror as exc:
        raise InputError(f"cannot listen on {shown}:{port}: unknown host ({exc.strerror})") from None
    except OSError as exc:
        reason = (exc.strerror or str(exc)).lower()
        raise InputError(f"cannot listen on {shown}:{port}: {reason}") from None


def _announce(settings: object, model: object = None, files: int = -1) -> None:
    """The banner: where it serves, how, and which model (its provenance: data hash and sequence count)."""
    from packseq.server.settings import Settings

    assert isinstance(settings, Settings)
    shown = f"[{settings.host}]" if ":" in settings.host else settings.host
    auth = "bearer token required" if settings.token else "no authentication"
    sessions = f"sessions in {settings.session_db}" if settings.session_db else "sessions in memory"
    if settings.sessions_url:
        from packseq.server.redis_sessions import shown_url

        sessions = f"sessions in {shown_url(settings.sessions_url)}"
    err_console.print(
        f"packseq serving on http://{shown}:{settings.port} ({settings.workers} worker(s), {auth}, {sessions}); "
        "schema at /openapi.json, docs at /docs (the docs page needs internet access for its scripts)",
        highlight=False,
        soft_wrap=True,
    )
    fd = f", {files} open files" if files > 0 else ""
    err_console.print(
        f"limits: headers {settings.max_header_bytes} bytes in {settings.header_timeout_s:g} s, keep-alive "
        f"{settings.keep_alive_s:g} s, {settings.limit_concurrency} connections per worker{fd}, "
        f"{settings.max_sessions} sessions ({settings.max_sessions_per_client} per client), "
        f"shutdown grace {settings.graceful_timeout_s:g} s",
        highlight=False,
        soft_wrap=True,
    )
    provenance = dict(getattr(model, "provenance", None) or {})
    if provenance:
        digest = str(provenance.get("content_hash", "?"))
        err_console.print(
            f"model: trained on {provenance.get('sequences', '?')} sequences from {provenance.get('source', '?')} "
            f"({digest[:19]}{'…' if len(digest) > 19 else ''}), default method {getattr(model, 'default_method', '?')}",
            highlight=False,
            markup=False,
            soft_wrap=True,
        )
    if not settings.loopback and settings.token is None:
        print(
            f"warning: serving on {settings.host}, which other machines can reach, without a token: anyone on the "
            "network can use this service; pass --token or set PACKSEQ_TOKEN",
            file=sys.stderr,
        )
