"""A probe plan: what a server runs on its model before it binds, so a bad model fails at start-up.

Validation checks each number of a model file on its own; a model can still be unusable as a whole (weights
that overflow together, a family whose tables disagree with the vocabulary). :func:`probe_model` plans the
request a client would send first, the model's whole vocabulary (up to ``max_objects``) with every method
the model offers, and starts a session with the default method. Any exception, or an answer that is not an
order of exactly the objects asked for, is a :class:`~packseq.errors.ModelError` naming the method and the
cause: one line, before the port is opened.
"""

from __future__ import annotations

import warnings
from typing import Any

from packseq.errors import ModelError, PackseqError, quote
from packseq.planning.options import PlanOptions, methods_for

__all__ = ["probe_model"]


def probe_model(model: Any, *, max_objects: int | None = None, origin: str = "model") -> None:
    """Plan the model's vocabulary with each of its methods; raise :class:`ModelError` if any fails."""
    from packseq.planning.planner import Planner

    objects = list(getattr(model, "vocabulary", ()) or ())
    if max_objects is not None:
        objects = objects[:max_objects]
    if not objects:
        return
    methods: list[str | None] = [None, *methods_for(model)]
    for method in methods:
        shown = method or "the default method"
        # numpy's overflow warnings would be printed once per request later; here they explain the failure
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                planner = Planner(model, PlanOptions(method=method, seed=0))
                plan = planner.plan(objects)
                if method is None:  # what POST /v1/sessions and its first placement do
                    session = planner.start(objects)
                    session.placed(session.next[0] if session.next else objects[0], 0.9)
            except PackseqError as exc:
                raise ModelError(
                    f"{origin}: a probe plan with {shown} of {len(objects)} objects fails: {exc}"
                ) from None
            except Exception as exc:  # the point of the probe: whatever would be a 500 later
                hint = f" after {caught[0].message}" if caught else ""
                raise ModelError(
                    f"{origin}: a probe plan with {shown} of {len(objects)} objects fails{hint} "
                    f"({type(exc).__name__}: {quote(str(exc))[1:-1]})"
                ) from None
        if sorted(plan.plan) != sorted(objects):
            raise ModelError(
                f"{origin}: a probe plan with {shown} of {len(objects)} objects returns {len(plan.plan)} "
                f"objects, not an order of those asked for (e.g. {quote(plan.plan[:3])})"
            )
