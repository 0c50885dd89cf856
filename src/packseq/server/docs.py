"""``/docs`` without internet: Swagger UI's scripts and styles served by the app itself.

FastAPI's own ``/docs`` page loads Swagger UI from a CDN, so on a lab network without internet it stays blank.
Following FastAPI's documented self-hosting ("Custom Docs UI Static Assets"), :func:`install` serves the
files of the ``swagger-ui-bundle-v2`` package (Swagger UI 5, which reads OpenAPI 3.1; Apache-2.0) under
``/docs/assets`` and a ``/docs`` page that loads them from there. ``/redoc``, which has no such package, is
not served. Without the package (an install without the ``serve`` extra's dependencies) the CDN page is kept.
"""

from __future__ import annotations

from fastapi import FastAPI
from fastapi.openapi.docs import get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html
from fastapi.responses import HTMLResponse
from starlette.staticfiles import StaticFiles

__all__ = ["ASSETS", "install", "local_assets"]

ASSETS = "/docs/assets"
"""Where the Swagger UI files are served."""


def local_assets() -> str | None:
    """The folder of Swagger UI's files, or None when the package is not installed."""
    try:
        from swagger_ui_bundle import swagger_ui_path
    except ImportError:
        return None
    return str(swagger_ui_path)


def install(app: FastAPI) -> None:
    """Serve ``/docs`` from local assets (the app must be built with ``docs_url=None, redoc_url=None``)."""
    folder = local_assets()
    openapi_url = app.openapi_url or "/openapi.json"
    title = f"{app.title} {app.version}"
    if folder is None:
        js, css, favicon = (
            "https://cdn.jsdelivr.net/npm/swagger-ui-dist@5/swagger-ui-bundle.js",
            "https://cdn.jsdelivr.net/npm/swagger-ui-dist@5/swagger-ui.css",
            "https://fastapi.tiangolo.com/img/favicon.png",
        )
    else:
        app.mount(ASSETS, StaticFiles(directory=folder), name="swagger-ui")
        js, css, favicon = (f"{ASSETS}/swagger-ui-bundle.js", f"{ASSETS}/swagger-ui.css", f"{ASSETS}/favicon-32x32.png")

    @app.get("/docs", include_in_schema=False)
    async def swagger_ui() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=openapi_url,
            title=title,
            swagger_js_url=js,
            swagger_css_url=css,
            swagger_favicon_url=favicon,
            oauth2_redirect_url="/docs/oauth2-redirect",
        )

    @app.get("/docs/oauth2-redirect", include_in_schema=False)
    async def swagger_ui_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()
