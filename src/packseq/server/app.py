"""The app factory. There is no module-level app: each call builds an independent one.

``create_app(model, settings=...)`` is what tests and embedding code use. ``create_app_from_env()`` is what
``packseq serve`` hands uvicorn (``factory=True``): every worker process calls it and reads its settings
from ``PACKSEQ_*`` environment variables (see :class:`~packseq.server.settings.Settings`).
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import APIRouter, Depends, FastAPI
from fastapi.routing import APIRoute

from packseq import __version__
from packseq.server import middleware
from packseq.server.deps import require_token
from packseq.server.routes import health, objects, predict, sessions
from packseq.server.routes import model as model_info
from packseq.server.service import Service
from packseq.server.settings import Settings
from packseq.server.work import short_gil_turns

__all__ = ["create_app", "create_app_from_env", "freeze_startup_objects", "single_threaded_blas"]

DESCRIPTION = """\
Predicts the order in which to pack objects into a box, learnt from people packing groceries in VR (BoxED).

* `POST /v1/predict`: the next chunk for the objects on the table; `POST /v1/plan`: a whole order.
* `/v1/sessions`: one packing episode at a time, reporting each placement (with stack detection).
* Every error is a 4xx `{"error": {"code", "message", ...}}`.
* When the server has a token, every `/v1` route needs `Authorization: Bearer <token>`; `/healthz` is open.
"""


def create_app(model: Any = None, *, settings: Settings | None = None) -> FastAPI:
    """A new app serving ``model`` (a loaded model, a model-file path, or None for ``settings.model``)."""
    settings = settings or Settings()
    if model is None or isinstance(model, str | Path):
        from packseq.modelfile import load_model

        model = load_model(model if model is not None else settings.model)
    service = Service(model, settings)
    service.warm_up()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        yield
        if settings.session_db is not None:  # release the file; a memory store must outlive a lifespan cycle
            service.close()

    app = FastAPI(
        title="packseq",
        version=__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
    )
    app.state.service = service
    app.state.settings = settings
    middleware.install(app)
    app.add_middleware(
        middleware.BodyGuardMiddleware,
        max_bytes=settings.max_body_bytes,
        json_prefixes=("/v1/predict", "/v1/plan", "/v1/sessions"),
    )

    # only a server with a token declares (and checks) bearer auth, so the OpenAPI schema says what it does
    guarded = [Depends(require_token)] if settings.token is not None else []
    for module in (predict, sessions, model_info, objects):  # the busiest routes first: they are matched in order
        _mount(app, module.router, guarded)
    _mount(app, health.router, [])
    if settings.study_db is not None:
        _mount_study(app, settings, guarded)
    return app


def _mount_study(app: FastAPI, settings: Settings, guarded: list[Any]) -> None:
    """The study's API (behind the token, like every /v1 route) and its page.

    With a token the page itself stays open (it holds nothing secret; a browser cannot send a header to
    load it): the experimenter opens ``/study#token=...`` and the page sends the token with each call.
    """
    from packseq.server.routes.study import create_page_router, create_router

    assert settings.study_db is not None
    if settings.token is None:
        app.include_router(create_router(settings.study_db))
    else:
        app.include_router(create_router(settings.study_db, include_page=False), dependencies=guarded)
        app.include_router(create_page_router(settings.study_db))


def _mount(app: FastAPI, router: APIRouter, dependencies: list[Any]) -> None:
    """Add a router's routes to the app itself: an included router costs ~0.1 ms of matching per request."""
    for route in router.routes:
        assert isinstance(route, APIRoute)
        app.add_api_route(
            route.path,
            route.endpoint,
            response_model=route.response_model,
            status_code=route.status_code,
            tags=route.tags,
            dependencies=[*route.dependencies, *dependencies],
            summary=route.summary,
            description=route.description,
            response_description=route.response_description,
            responses=route.responses,
            methods=None if route.methods is None else sorted(route.methods),  # FastAPI keeps a set of them
            name=route.name,
        )


def create_app_from_env() -> FastAPI:
    """The app for one uvicorn worker, configured by ``PACKSEQ_*`` environment variables."""
    app = create_app(settings=Settings.from_env())
    single_threaded_blas()
    short_gil_turns()
    freeze_startup_objects()
    return app


def single_threaded_blas() -> None:
    """One BLAS thread per server process: the workers are the parallelism, and the models' arrays are tiny.

    A multi-threaded OpenBLAS in each of two workers on two cores spins threads against each other; measured
    by ``bench/serve.py`` with new 24-object plans: 889 requests/s, 1,161 with one BLAS thread. For a server
    process only; a library call must not change the process's thread pools.
    """
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


def freeze_startup_objects() -> None:
    """Exclude what start-up allocated (model, FastAPI, pydantic) from garbage collection: fewer, shorter
    GC pauses in the latency tail. For a server process only; a library call must not change the GC."""
    import gc

    gc.collect()
    gc.freeze()
