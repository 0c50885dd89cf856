"""The prediction service: a FastAPI app built by :func:`create_app` (no module-level app).

The names below are loaded on first use, so ``packseq.server.errors`` (which the client imports) does not
pull in FastAPI.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from packseq.server.app import create_app, create_app_from_env
    from packseq.server.settings import Settings

__all__ = ["Settings", "create_app", "create_app_from_env"]

_HOMES = {
    "Settings": "packseq.server.settings",
    "create_app": "packseq.server.app",
    "create_app_from_env": "packseq.server.app",
}


def __getattr__(name: str) -> Any:
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(_HOMES[name]), name)
