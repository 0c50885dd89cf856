"""One router per resource; :func:`packseq.server.app.create_app` mounts them."""

__all__ = []
