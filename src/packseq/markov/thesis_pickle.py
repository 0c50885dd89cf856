"""Import the thesis's own model: a pickle of level tables, read without running its code.

The format (the thesis's Python server): a list with one entry per state (index 0 is ``<start>``, then the
24 BoxED objects in catalogue order, by YCB number), each a list of levels, each a list of
``(state index, probability)`` tuples; the numbers may be numpy scalars.

Unpickling can execute arbitrary code, so :class:`RestrictedUnpickler` resolves exactly the globals numpy
scalars pickle through — ``numpy.core.multiarray.scalar`` / ``numpy._core.multiarray.scalar``, ``numpy.dtype``
and, for pickles written by Python 3 at protocols 0-2, ``_codecs.encode`` (latin1 text to the scalar's bytes)
— each wrapped so that only plain numeric dtypes (bool, int, uint, float; no fields, no objects) of exactly
their item size can be built. Anything else — ``os.system``, ``builtins.eval``, a class — is refused with a
:class:`~packseq.errors.ModelError` before it can run. The result is then checked to have exactly the shape
above. An imported model keeps its level tables exactly as given (order, probabilities, even levels that a
breadth-first search of its first level would not produce); its transition probabilities are its first
levels.

The pickle is bounded before its shape is checked: at most :data:`MAX_PICKLE_BYTES` of file, nesting at most
:data:`MAX_DEPTH` containers deep and at most :data:`MAX_OBJECTS` objects counted as the tree they expand to (a
pickle's memo lets a few kilobytes reference one list 8**30 times); values quoted in errors are capped by
:func:`packseq.errors.quote`.
"""

from __future__ import annotations

import io
import pickle
import stat
from pathlib import Path
from typing import Any

import numpy as np

from packseq.catalogue import CATALOGUE, START
from packseq.errors import ModelError, quote
from packseq.markov._sparse import CSR
from packseq.markov.chain import MarkovChain

__all__ = [
    "MAX_DEPTH",
    "MAX_OBJECTS",
    "MAX_PICKLE_BYTES",
    "RestrictedUnpickler",
    "chain_from_tables",
    "check_bounds",
    "dumps_tables",
    "load_chain",
    "parse_tables",
    "safe_loads",
]


MAX_PICKLE_BYTES = 16 * 2**20
"""Largest legacy pickle read (the thesis's is about 20 KB)."""
MAX_DEPTH = 6
"""Deepest nesting accepted: the format needs 4 (states, levels, level, pair), numpy scalars add none."""
MAX_OBJECTS = 1_000_000
"""Most objects accepted, counting a shared reference each time it is reached (25 full tables are about 60,000)."""

_SCALAR = ("numpy.core.multiarray", "numpy._core.multiarray")
_NUMERIC_KINDS = "biuf"


def _check_dtype(dtype: Any) -> np.dtype:
    if not isinstance(dtype, np.dtype) or dtype.kind not in _NUMERIC_KINDS or dtype.fields is not None:
        raise ModelError(f"refusing numpy dtype {quote(dtype)}: only plain bool/int/float scalars are allowed")
    if dtype.hasobject or dtype.subdtype is not None:
        raise ModelError(f"refusing numpy dtype {quote(dtype)}: only plain bool/int/float scalars are allowed")
    return dtype


def _safe_dtype(*args: Any) -> np.dtype:
    """``numpy.dtype(...)`` for a numeric type code only (the pickle's BUILD step then sets byte order)."""
    if not args or not isinstance(args[0], str) or not all(isinstance(a, bool | int) for a in args[1:]):
        raise ModelError(f"refusing numpy.dtype{quote(args)}: expected a numeric type code such as 'f8'")
    try:
        dtype = np.dtype(args[0])
    except TypeError:
        raise ModelError(f"refusing numpy.dtype({quote(args[0])}): not a type code") from None
    return _check_dtype(dtype)


def _safe_scalar(dtype: Any, data: Any = None) -> Any:
    """``numpy.core.multiarray.scalar(dtype, bytes)`` for a numeric dtype and exactly its item size."""
    dtype = _check_dtype(dtype)
    if isinstance(data, str):  # Python 2 pickles read with encoding="latin1"
        data = data.encode("latin1")
    if not isinstance(data, bytes) or len(data) != dtype.itemsize:
        raise ModelError(f"refusing numpy scalar data {quote(data)} for dtype {dtype}")
    return np.frombuffer(data, dtype=dtype)[0]


def _safe_latin1(text: Any, encoding: Any = "latin1") -> bytes:
    """``_codecs.encode(str, "latin1")``: how Python 3 writes ``bytes`` (a scalar's data) at protocols 0-2."""
    if not isinstance(text, str) or encoding not in ("latin1", "latin-1"):
        raise ModelError(
            f"refusing _codecs.encode({quote(text, 40)}, {quote(encoding)}): only latin1 text is allowed"
        )
    return text.encode("latin1")


class RestrictedUnpickler(pickle.Unpickler):
    """An unpickler that resolves only the numpy scalar constructors (see the module docstring)."""

    def find_class(self, module: str, name: str) -> Any:
        if name == "scalar" and module in _SCALAR:
            return _safe_scalar
        if module == "numpy" and name == "dtype":
            return _safe_dtype
        if module == "_codecs" and name == "encode":
            return _safe_latin1
        raise ModelError(
            f"refusing to load {quote(f'{module}.{name}')[1:-1]}: a legacy model may contain only lists, tuples, "
            "ints, floats and numpy number scalars (this pickle would run other code)"
        )

    def persistent_load(self, pid: Any) -> Any:
        raise ModelError("refusing a pickle with persistent references")


def safe_loads(data: bytes) -> Any:
    """Unpickle with :class:`RestrictedUnpickler`; every failure is a :class:`ModelError`."""
    try:
        return RestrictedUnpickler(io.BytesIO(data), encoding="latin1").load()
    except ModelError:
        raise
    except RecursionError:
        raise ModelError("not a readable pickle (nested too deeply)") from None
    except Exception as exc:  # truncated or corrupt data raise many types
        raise ModelError(f"not a readable pickle ({type(exc).__name__}: {quote(str(exc))[1:-1]})") from None


def check_bounds(obj: Any) -> None:
    """Refuse an object nested deeper than :data:`MAX_DEPTH` or expanding to more than :data:`MAX_OBJECTS`.

    Walks the object as a tree without recursion and stops at the first bound, so the cost is at most
    ``MAX_OBJECTS`` steps whatever the pickle's shared references expand to.
    """
    stack: list[tuple[Any, int]] = [(obj, 1)]
    seen = 0
    while stack:
        value, depth = stack.pop()
        seen += 1
        if seen > MAX_OBJECTS:
            raise ModelError(f"the pickle holds more than {MAX_OBJECTS:,} objects (counting shared references)")
        if isinstance(value, list | tuple | set | frozenset | dict):
            if depth > MAX_DEPTH:
                raise ModelError(f"the pickle nests containers more than {MAX_DEPTH} deep (the format needs 4)")
            items = value.items() if isinstance(value, dict) else value
            stack.extend((item, depth + 1) for item in items)


def _is_int(v: Any) -> bool:
    return isinstance(v, int | np.integer) and not isinstance(v, bool | np.bool_)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool | np.bool_)


def parse_tables(obj: Any, *, n_states: int) -> list[list[list[tuple[int, float]]]]:
    """Check the unpickled object's shape; returns ``tables[state][level] = [(index, probability), ...]``."""
    if not isinstance(obj, list | tuple):
        raise ModelError(f"expected a list with one entry per state, got {type(obj).__name__}")
    if len(obj) != n_states:
        raise ModelError(
            f"expected {n_states} states ({START} and the {n_states - 1} catalogue objects), got {len(obj)}"
        )
    tables: list[list[list[tuple[int, float]]]] = []
    for s, levels in enumerate(obj):
        if not isinstance(levels, list | tuple):
            raise ModelError(f"state {s}: expected a list of levels, got {type(levels).__name__}")
        parsed = []
        for k, level in enumerate(levels):
            if not isinstance(level, list | tuple):
                raise ModelError(f"state {s} level {k + 1}: expected a list of (index, probability)")
            entries = []
            for e, entry in enumerate(level):
                at = f"state {s} level {k + 1} entry {e}"
                if not isinstance(entry, list | tuple) or len(entry) != 2:
                    raise ModelError(f"{at}: expected an (index, probability) pair, got {quote(entry)}")
                idx, prob = entry
                if not _is_int(idx) or not 1 <= int(idx) < n_states:
                    raise ModelError(f"{at}: state index must be an integer in 1..{n_states - 1}, got {quote(idx)}")
                if not _is_number(prob) or not 0 <= prob <= 1:  # compared before float(): 2**2000 overflows it
                    raise ModelError(f"{at}: probability must be a number in [0, 1], got {quote(prob)}")
                entries.append((int(idx), float(prob)))
            parsed.append(entries)
        tables.append(parsed)
    return tables


def chain_from_tables(tables: list[list[list[tuple[int, float]]]], states: list[str]) -> MarkovChain:
    """A chain whose transitions are the first levels and whose level tables are ``tables`` exactly."""
    n = len(states)
    rows, cols, vals = [], [], []
    for s, levels in enumerate(tables):
        seen: set[int] = set()
        for j, p in levels[0] if levels else []:
            if j in seen:
                raise ModelError(f"state {s} level 1: state index {j} is listed twice")
            seen.add(j)
            if p > 0:
                rows.append(s)
                cols.append(j)
                vals.append(p)
        total = sum(p for _, p in (levels[0] if levels else []))
        if total > 1 + 1e-6:
            raise ModelError(f"state {s} ({quote(states[s])}) level 1: probabilities sum to {total:.9g}, more than 1")
    probs = CSR.from_coo(vals, rows, cols, (n, n))
    return MarkovChain(states, probs, explicit_levels=tables)


def load_chain(path: str | Path) -> tuple[MarkovChain, bytes]:
    """Read the thesis's pickle at ``path`` into a chain (BoxED catalogue names); also returns the file's bytes."""
    path = Path(path)
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise ModelError(f"{path}: not a regular file")
        if info.st_size > MAX_PICKLE_BYTES:
            raise ModelError(
                f"{path}: {info.st_size:,} bytes, more than the {MAX_PICKLE_BYTES:,} a legacy model may have"
            )
        data = path.read_bytes()
    except FileNotFoundError:
        raise ModelError(f"{path}: no such file") from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read ({exc.strerror or exc})") from None
    states = [START, *CATALOGUE.keys]
    try:
        obj = safe_loads(data)
        check_bounds(obj)
        tables = parse_tables(obj, n_states=len(states))
        return chain_from_tables(tables, states), data
    except RecursionError:
        raise ModelError(f"{path}: the pickle is nested too deeply") from None
    except ModelError as exc:
        raise ModelError(f"{path}: {exc}") from None


def dumps_tables(chain: MarkovChain, *, numpy_scalars: bool = True) -> bytes:
    """The legacy pickle of a chain's level tables (for tests and for feeding the thesis's own server)."""
    tables = []
    for state in chain.states:
        levels = []
        for level in chain.levels(state):
            entries = []
            for name, p in level:
                j = chain.index(name)
                entries.append((np.int64(j), np.float64(p)) if numpy_scalars else (j, p))
            levels.append(entries)
        tables.append(levels)
    return pickle.dumps(tables, protocol=2)
