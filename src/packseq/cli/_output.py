"""Shared output helpers: the only place that writes JSON or rich tables to the terminal."""

from __future__ import annotations

import sys
from typing import Any

import orjson
from rich.console import Console

console = Console()
err_console = Console(stderr=True)


def _default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (set, frozenset, tuple)):
        return list(obj)
    if hasattr(obj, "__fspath__"):
        return str(obj)
    raise TypeError(f"cannot serialise {type(obj).__name__}")


def dumps(obj: Any, *, indent: bool = False) -> bytes:
    """JSON bytes (orjson), handling numpy scalars and arrays."""
    option = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS
    if indent:
        option |= orjson.OPT_INDENT_2
    return orjson.dumps(obj, default=_default, option=option)


def print_json(obj: Any, *, indent: bool = True) -> None:
    """Write one JSON document to stdout."""
    sys.stdout.buffer.write(dumps(obj, indent=indent) + b"\n")
    sys.stdout.buffer.flush()
