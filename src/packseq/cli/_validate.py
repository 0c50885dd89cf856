"""Shared checks for command-line values, run while the command line is parsed, before any work.

Each factory returns a typer ``callback``: a bad value becomes an :class:`InputError` naming the option, one
line and exit code 1 ("--alpha must be a finite number between 0 and 1 (exclusive), got nan"), like the
commands' own checks. Paths are checked the same way, the message starting with the path: an input must be a
readable regular file (or folder), never a FIFO, a device or a symlink loop that would hang or fail half-way;
an output's folder must exist and be writable. :func:`atomic_output` then writes through a temporary file
renamed into place, so a failure leaves nothing half-written behind.
"""

from __future__ import annotations

import math
import os
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import typer

from packseq.errors import InputError

INT64_MAX = 2**63 - 1
"""Largest integer SQLite and numpy store; seeds and ids above it are refused rather than overflowing."""

Callback = Callable[..., Any]


class _Bad(Exception):
    """A value a check refuses; :func:`_callback` names the option and turns it into an InputError."""


def _name(param: Any) -> str:
    if getattr(param, "param_type_name", "") == "argument":
        return str(param.metavar or (param.name or "value").upper())
    opts = sorted(getattr(param, "opts", []) or [param.name or "value"], key=len)
    return opts[-1]


def _callback(check: Callable[[Any], Any], *, named: bool = True) -> Callback:
    """A typer callback running ``check``; its message follows the option's name (or, for paths, stands alone:
    it starts with the path)."""

    def callback(param: typer.CallbackParam, value: Any) -> Any:
        try:
            return check(value)
        except _Bad as exc:
            raise InputError(f"{_name(param)} {exc}" if named else str(exc)) from None

    return callback


def _interval(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    if low is not None and high is not None and low_open == high_open:
        return f"between {low:g} and {high:g} ({'exclusive' if low_open else 'inclusive'})"
    left = "(" if low_open or low is None else "["
    right = ")" if high_open or high is None else "]"
    return f"{left}{'-inf' if low is None else f'{low:g}'}, {'inf' if high is None else f'{high:g}'}{right}"


def number(
    low: float | None = None, high: float | None = None, *, low_open: bool = False, high_open: bool = False
) -> Callback:
    """A finite number in the given interval (``None`` passes: the option was not given)."""
    interval = _interval(low, high, low_open, high_open)
    interval = interval if interval.startswith("between") else f"in {interval}"

    def check(value: float | None) -> float | None:
        if value is None:
            return None
        bad = not math.isfinite(value)
        bad = bad or (low is not None and (value <= low if low_open else value < low))
        bad = bad or (high is not None and (value >= high if high_open else value > high))
        if bad:
            raise _Bad(f"must be a finite number {interval}, got {value:g}")
        return value

    return _callback(check)


def probability() -> Callback:
    """Strictly between 0 and 1: an alpha, a target power."""
    return number(0.0, 1.0, low_open=True, high_open=True)


def fraction() -> Callback:
    """From 0 to 1 inclusive: a support threshold or an edge-probability cut."""
    return number(0.0, 1.0)


def integer(low: int = -INT64_MAX - 1, high: int = INT64_MAX) -> Callback:
    """An integer in ``[low, high]`` (``None`` passes)."""

    def check(value: int | None) -> int | None:
        if value is not None and not low <= value <= high:
            raise _Bad(f"must be an integer, at least {low} and at most {high}, got {value}")
        return value

    return _callback(check)


def _stat(path: Path) -> os.stat_result | None:
    try:
        return path.stat()
    except FileNotFoundError:
        return None
    except OSError as exc:  # a symlink loop (ELOOP), a path through a regular file (ENOTDIR), no permission
        raise _Bad(f"{path}: cannot be read ({exc.strerror or exc})") from None


def input_file(*, folder_ok: bool = False, stdin_ok: bool = False) -> Callback:
    """An existing, readable regular file (or folder, with ``folder_ok``); ``-`` is stdin with ``stdin_ok``."""

    def check(value: Path | str | None) -> Path | str | None:
        if value is None or (stdin_ok and str(value) == "-"):
            return value
        path = Path(value)
        st = _stat(path)
        if st is None:
            raise _Bad(f"{path}: no such file")
        if stat.S_ISDIR(st.st_mode):
            if not folder_ok:
                raise _Bad(f"{path}: is a folder; expected a file")
        elif not stat.S_ISREG(st.st_mode):
            raise _Bad(f"{path}: not a regular file (a pipe or device cannot be read as input)")
        if not os.access(path, os.R_OK):
            raise _Bad(f"{path}: no permission to read it")
        return value

    return _callback(check, named=False)


def input_folder(*, file_ok: bool = False, what: str | None = None) -> Callback:
    """An existing folder (or a regular file too, with ``file_ok``: a sequence file); ``what`` it should be."""

    def check(value: Path | None) -> Path | None:
        if value is None:
            return None
        st = _stat(value)
        if st is None:
            raise _Bad(f"{value}: does not exist (expected {expected})")
        if stat.S_ISDIR(st.st_mode) or (file_ok and stat.S_ISREG(st.st_mode)):
            return value
        raise _Bad(f"{value}: not a folder (expected {expected})")

    expected = what or ("a folder or a regular sequence file" if file_ok else "a folder")

    return _callback(check, named=False)


SQLITE_HEADER = b"SQLite format 3\x00"


def sqlite_file(*, output: bool) -> Callback:
    """A SQLite database file, which may be missing (the command says what that means): an existing one must be
    a regular file starting with SQLite's header (an empty file is a new database). With ``output`` the
    command may create it, so its folder must be writable."""

    def check(value: Path | None) -> Path | None:
        if value is None:
            return None
        if output:
            check_output(value)
        st = _stat(value)
        if st is None:
            return value
        if not stat.S_ISREG(st.st_mode):
            raise _Bad(f"{value}: not a regular file; expected a SQLite database file")
        with open(value, "rb") as handle:
            head = handle.read(len(SQLITE_HEADER))
        if head and head != SQLITE_HEADER:
            raise _Bad(f"{value}: not a SQLite database")
        return value

    return _callback(check, named=False)


def choice(*allowed: str) -> Callback:
    """One of ``allowed`` (case-insensitive; returned lower-cased)."""

    def check(value: str | None) -> str | None:
        if value is None:
            return None
        if value.lower() not in allowed:
            raise _Bad(f"must be one of {', '.join(allowed)}, got {value!r}")
        return value.lower()

    return _callback(check)


def output_file() -> Callback:
    """A file that can be written: its folder exists and is writable, and it is not itself a folder."""

    def check(value: Path | None) -> Path | None:
        if value is not None:
            check_output(value)
        return value

    return _callback(check, named=False)


def check_output(path: Path) -> None:
    """Refuse an output path before any work (naming the path and why)."""
    for ancestor in path.parents:  # a path through a regular file: name the file
        if ancestor.is_file():
            raise _Bad(f"{path}: '{ancestor}' is a file, not a folder")
    st = _stat(path)
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise _Bad(f"{path}: is a folder, not a file; give a file name such as {path / ('output' + path.suffix)}")
    parent = path.parent
    parent_st = _stat(parent)
    if parent_st is None:
        raise _Bad(f"{path}: folder '{parent}' does not exist")
    if not stat.S_ISDIR(parent_st.st_mode):
        raise _Bad(f"{path}: '{parent}' is not a folder")
    if st is not None and not stat.S_ISREG(st.st_mode):
        return  # a device or pipe (/dev/stdout): written in place; errors are reported when writing
    try:  # the only honest test of "can I create a file here" (read-only mounts, /proc, ACLs)
        with tempfile.NamedTemporaryFile(dir=parent, prefix=f".{path.name}.", suffix=".check"):
            pass
    except OSError as exc:
        raise _Bad(f"{path}: cannot write in {str(parent)!r} ({exc.strerror or exc})") from None


@contextmanager
def atomic_output(path: Path) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success it replaces ``path``, on failure it is removed.

    A device or pipe (``/dev/stdout``, ``/dev/full``) is written in place: it cannot be renamed over. Any
    ``OSError`` (disk full, permissions) becomes one :class:`InputError` naming the path.
    """
    path = Path(path)
    try:
        special = path.exists() and not path.is_file()
    except OSError:
        special = False
    if special:
        try:
            yield path
        except OSError as exc:
            raise InputError(f"{path}: cannot write ({exc.strerror or exc})") from None
        return
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix or ".tmp")
    os.close(fd)
    tmp = Path(name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # as open() would have made it, not mkstemp's 0600
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise InputError(f"{path}: cannot write ({exc.strerror or exc})") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_output`)."""
    with atomic_output(path) as tmp, open(tmp, "wb") as handle:
        handle.write(data)
        handle.flush()
