"""The prediction service: a FastAPI app built by :func:`create_app` (no module-level app)."""

from packseq.server.app import create_app, create_app_from_env
from packseq.server.settings import Settings

__all__ = ["Settings", "create_app", "create_app_from_env"]
