"""Shared output helpers: the only place that writes JSON or rich tables to the terminal."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import orjson
from rich.console import Console

console = Console()
err_console = Console(stderr=True)

Advance = Callable[..., None]
"""``advance(n, description=None)``: what :func:`progress` yields."""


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


@contextmanager
def progress(description: str, total: int, enabled: bool = True) -> Iterator[Advance | None]:
    """A rich progress bar on stderr, so stdout stays clean for ``--json`` and pipes; yields ``advance``.

    ``advance(n, description=None)`` moves the bar by ``n`` (and may relabel it). Only on a terminal: a
    transient bar on a file or pipe would leave a stray empty line in it. Yields ``None`` when disabled.
    """
    if not enabled or total <= 0 or not err_console.is_terminal:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("{task.description:<40}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=err_console,
        transient=True,
    ) as bar:
        task = bar.add_task(description, total=total)

        def advance(n: int = 1, description: str | None = None) -> None:
            bar.update(task, advance=n, description=description)

        yield advance


def Table(*args: Any, **kwargs: Any) -> Any:
    """A rich table whose title, caption and cells are shown as written, never read as markup.

    Names come from data and model files (a folder ``[red]p3_s1``, an event id with ``[/x]``): rich would
    style them, drop them or raise ``MarkupError``. Styling goes through ``style=`` arguments instead.
    """
    from rich.table import Table as RichTable
    from rich.text import Text

    class _LiteralTable(RichTable):
        def add_row(self, *cells: Any, **options: Any) -> None:
            super().add_row(*(Text(c) if isinstance(c, str) else c for c in cells), **options)

    for key in ("title", "caption"):
        if isinstance(kwargs.get(key), str):
            kwargs[key] = Text(kwargs[key])
    if args and isinstance(args[0], str):
        args = (Text(args[0]), *args[1:])
    return _LiteralTable(*args, **kwargs)
