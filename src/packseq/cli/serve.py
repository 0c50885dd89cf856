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

import typer

from packseq.cli import _validate as v
from packseq.cli._output import err_console

__all__ = ["check_can_listen", "register", "serve"]

MAX_WORKERS = 256
MAX_OBJECTS = 100_000
MAX_SESSIONS = 10_000_000
MAX_SESSION_IDLE_S = 366 * 86_400.0  # a year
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
) -> None:
    """Serve predictions and planning sessions over HTTP (JSON; schema at /openapi.json, docs at /docs)."""
    from packseq._extras import require

    uvicorn = require("serve", "uvicorn", feature="packseq serve")
    require("serve", "fastapi", feature="packseq serve")
    from packseq.errors import InputError
    from packseq.modelfile import load_model
    from packseq.server.app import create_app, freeze_startup_objects, single_threaded_blas
    from packseq.server.settings import Settings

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
        )
        if sessions is not None:
            _check_sessions(settings)
        loaded = load_model(model)  # fail here, once, on a bad model file, not in every worker
        check_can_listen(host, port)  # before the banner, so a busy port is one error line, not a banner and a log
        _announce(settings, loaded)
        common = {"host": host, "port": port, "log_level": log_level, "access_log": access_log}
        if workers == 1:
            app = create_app(loaded, settings=settings)
            single_threaded_blas()
            freeze_startup_objects()
            uvicorn.run(app, **common)
        else:
            os.environ.update(settings.to_env())
            uvicorn.run("packseq.server.app:create_app_from_env", factory=True, workers=workers, **common)
    finally:
        if temp_dir is not None:
            shutil.rmtree(temp_dir, ignore_errors=True)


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


def _announce(settings: object, model: object = None) -> None:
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
