"""Versioned JSON model files: the chain, every order-model family, the vocabulary and provenance.

``save_model`` / ``load_model`` write and read the file described in docs/model-format.md (the model itself
is :class:`packseq.model.Model`, trained by :func:`packseq.training.train_model`), and
``load_model(None)`` returns the default model shipped inside the package (trained by ``packseq train`` on
BoxED). Loading validates everything and names the field that is wrong, e.g.
``model.json: chain.transitions[12][4]: expected a number in [0.0, 1.0], got 1.5``.

Every number in the families and the placement section must be finite and at most :data:`MAX_PARAMETER` in
magnitude (an attribute weight of 1e308 would overflow the first matrix product), every integer at most
2**63 − 1; the error names the field path (``families['attributes'].weights[3]``).

A family kind this packseq does not know (a file written by a newer version, or by a plug-in that is not
installed) is skipped with a warning and kept verbatim, so saving the model again does not lose it.
"""

from __future__ import annotations

import functools
import os
import warnings
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import orjson

from packseq import __version__
from packseq.catalogue import START
from packseq.errors import ModelError, quote
from packseq.markov.chain import MarkovChain
from packseq.model import Model
from packseq.models.base import OrderModel

__all__ = [
    "DEFAULT_MODEL_COMMAND",
    "MAX_PARAMETER",
    "check_numbers",
    "default_model",
    "default_model_bytes",
    "dumps_model",
    "import_legacy",
    "load_model",
    "loads_model",
    "model_from_dict",
    "model_to_dict",
    "save_model",
]

FORMAT = "packseq-model"
SCHEMA_VERSION = 1
"""Bumped whenever the file layout changes incompatibly; this packseq reads versions up to this one."""

DEFAULT_MODEL = "default_model.json"

MAX_PARAMETER = 1e12
"""Largest magnitude of a stored float (BoxED's largest, an object volume, is about 2e3; a count is an integer)."""
_MAX_INT = 2**63 - 1


# --- writing -----------------------------------------------------------------------------------------


def model_to_dict(model: Model) -> dict[str, Any]:
    """The JSON document of a model file."""
    families = {k: f.to_dict() for k, f in sorted(model.families.items())}
    families.update(model.unknown_families)
    return {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "packseq_version": __version__,
        "names": model.names,
        "options": model.options,
        "vocabulary": list(model.vocabulary),
        "provenance": model.provenance,
        "chain": model.chain.to_dict(),
        "families": dict(sorted(families.items())),
        **_placement_section(model),
        **({"temperatures": dict(sorted(model.temperatures.items()))} if model.temperatures else {}),
    }


def _placement_section(model: Model) -> dict[str, Any]:
    if model.placement is None:
        return {}
    from packseq.placement.section import section_to_dict

    return {"placement": section_to_dict(model.placement)}


def dumps_model(model: Model) -> bytes:
    """Indented JSON, with one transition per line so the file stays readable and diffable."""
    doc = model_to_dict(model)
    rows = doc["chain"]["transitions"]
    doc["chain"]["transitions"] = "\x00TRANSITIONS\x00"
    option = orjson.OPT_INDENT_2 | orjson.OPT_SERIALIZE_NUMPY
    text = orjson.dumps(doc, option=option)
    body = b",\n".join(b"      " + orjson.dumps(r, option=orjson.OPT_SERIALIZE_NUMPY) for r in rows)
    block = b"[\n" + body + b"\n    ]" if rows else b"[]"
    return text.replace(b'"\\u0000TRANSITIONS\\u0000"', block) + b"\n"


def save_model(model: Model, path: str | Path) -> Path:
    """Write ``model`` to ``path`` (JSON, see docs/model-format.md); returns the path."""
    path = Path(path)
    try:
        path.write_bytes(dumps_model(model))
    except OSError as exc:
        raise ModelError(f"{path}: cannot write the model file ({exc.strerror or exc})") from None
    return path


# --- reading -----------------------------------------------------------------------------------------


def check_numbers(value: Any, where: str) -> None:
    """Refuse a non-finite or oversized number anywhere in ``value`` (a JSON tree), naming its field path.

    Iterative, so a deeply nested file costs no recursion; the JSON parser has already bounded its depth. Paths
    are built only for the value reported, and a flat list of floats is checked in one pass (a placement
    section holds thousands of coordinates), so checking costs a few milliseconds, not a tenth of a second.
    """
    stack: list[tuple[Any, Any]] = [(value, where)]
    while stack:
        item, path = stack.pop()
        if isinstance(item, bool) or item is None or isinstance(item, str):
            continue
        if isinstance(item, int):
            if abs(item) > _MAX_INT:
                raise ModelError(
                    f"{_path(path)}: expected an integer of magnitude at most 2**63 - 1, got {quote(item)}"
                )
        elif isinstance(item, float):
            if not -MAX_PARAMETER <= item <= MAX_PARAMETER:  # NaN compares false
                raise ModelError(
                    f"{_path(path)}: expected a finite number of magnitude at most {MAX_PARAMETER:g}, got {quote(item)}"
                )
        elif isinstance(item, Mapping):
            stack.extend(reversed([(v, (path, k, True)) for k, v in item.items()]))  # the first bad field is reported
        elif isinstance(item, list | tuple):
            if all(type(v) is float and -MAX_PARAMETER <= v <= MAX_PARAMETER for v in item):
                continue
            stack.extend(reversed([(v, (path, i, False)) for i, v in enumerate(item)]))


def _path(path: Any) -> str:
    """The dotted / indexed field path of a lazily built ``(parent, key, is_mapping)`` chain."""
    parts = []
    while isinstance(path, tuple):
        path, key, mapping = path
        parts.append(f".{key}" if mapping and _is_field(key) else f"[{quote(key)}]" if mapping else f"[{key}]")
    return path + "".join(reversed(parts))


def _is_field(key: Any) -> bool:
    return isinstance(key, str) and key.isidentifier() and len(key) <= 64


def model_from_dict(doc: Any, *, origin: str = "model", strict_families: bool = True) -> Model:
    """Validate and build a model from its JSON document; errors start with ``origin`` and the field path.

    With ``strict_families=False`` a family whose data its class refuses is skipped with a warning (and kept
    verbatim, like an unknown kind) instead of failing the whole model.
    """
    from packseq import models

    try:
        return _model_from_dict(doc, models, strict_families, origin)
    except ModelError as exc:
        raise ModelError(f"{origin}: {exc}") from None


def _model_from_dict(doc: Any, models: Any, strict_families: bool = True, origin: str = "model") -> Model:
    if not isinstance(doc, Mapping):
        raise ModelError(f"expected a JSON object, got {type(doc).__name__}")
    if doc.get("format") != FORMAT:
        shown = quote(doc.get("format"))
        raise ModelError(f"format: expected {quote(FORMAT)}, got {shown} (is this a packseq model file?)")
    version = doc.get("schema_version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise ModelError(f"schema_version: expected a positive integer, got {quote(version)}")
    if version > SCHEMA_VERSION:
        raise ModelError(
            f"schema_version: the file has schema {version}, written by packseq {doc.get('packseq_version', '?')}; "
            f"this packseq {__version__} reads schema {SCHEMA_VERSION} and older — upgrade packseq"
        )
    for key in ("vocabulary", "chain"):
        if key not in doc:
            raise ModelError(f"{key}: missing")
    vocabulary = doc["vocabulary"]
    if not isinstance(vocabulary, list) or not all(isinstance(v, str) for v in vocabulary):
        raise ModelError("vocabulary: expected a list of object names")
    if len(set(vocabulary)) != len(vocabulary):
        dup = next(v for i, v in enumerate(vocabulary) if v in vocabulary[:i])
        raise ModelError(f"vocabulary: {quote(dup)} is listed twice")
    names = doc.get("names", "vocabulary")
    if names not in ("catalogue", "vocabulary"):
        raise ModelError(f"names: expected 'catalogue' or 'vocabulary', got {quote(names)}")
    for key in ("options", "provenance", "families"):
        if not isinstance(doc.get(key, {}), Mapping):
            raise ModelError(f"{key}: expected an object, got {type(doc[key]).__name__}")
    chain = MarkovChain.from_dict(doc["chain"], where="chain")
    known = set(vocabulary)
    for i, state in enumerate(chain.states[1:], start=1):
        if state not in known:
            raise ModelError(f"chain.states[{i}]: {quote(state)} is not in the vocabulary")
    if START in known:
        raise ModelError(f"vocabulary: {quote(START)} is a state, not an object")
    families: dict[str, OrderModel] = {}
    unknown: dict[str, Any] = {}
    registered = set(models.available())
    for kind, data in (doc.get("families") or {}).items():
        if kind not in registered:
            warnings.warn(
                f"model family {quote(kind)} is not known to packseq {__version__} (known: "
                f"{', '.join(sorted(registered)) or 'none'}); it is kept in the file but cannot be used",
                stacklevel=3,
            )
            unknown[kind] = data
            continue
        if not isinstance(data, Mapping):
            raise ModelError(f"families[{quote(kind)}]: expected an object, got {type(data).__name__}")
        try:
            check_numbers(data, f"families[{quote(kind)}]")
            try:
                families[kind] = models.get(kind).from_dict(dict(data))
            except ModelError as exc:
                raise ModelError(f"families[{quote(kind)}]: {exc}") from None
            except (KeyError, TypeError, ValueError, IndexError) as exc:
                raise ModelError(f"families[{quote(kind)}]: invalid ({type(exc).__name__}: {exc})") from None
        except ModelError as exc:
            if strict_families:
                raise
            warnings.warn(f"{origin}: {exc}; family {quote(kind)} skipped", stacklevel=3)
            unknown[kind] = data
    placement = None
    if doc.get("placement") is not None:
        from packseq.placement.section import section_from_dict

        try:
            check_numbers(doc["placement"], "placement")
            placement = section_from_dict(doc["placement"])
        except ModelError as exc:
            if strict_families:
                raise
            warnings.warn(f"{origin}: {exc}; the placement section is skipped", stacklevel=3)
    temperatures = _temperatures(doc.get("temperatures"))
    return Model(
        temperatures=temperatures,
        chain=chain,
        families=families,
        provenance=dict(doc.get("provenance") or {}),
        vocabulary=tuple(vocabulary),
        options=dict(doc.get("options") or {}),
        names=names,
        unknown_families=unknown,
        placement=placement,
    )


def _temperatures(section: Any) -> dict[str, float]:
    """The optional ``temperatures`` section: method key -> positive number (files before it have none)."""
    if section is None:
        return {}
    if not isinstance(section, Mapping):
        raise ModelError(f"temperatures: expected an object (method -> positive number), got {type(section).__name__}")
    out: dict[str, float] = {}
    for key, value in section.items():
        ok = not isinstance(value, bool) and isinstance(value, int | float) and 0 < value <= 100 and value == value
        if not ok:
            raise ModelError(f"temperatures[{key!r}]: expected a number in (0, 100], got {value!r}")
        out[str(key)] = float(value)
    return out


def loads_model(data: bytes | str, *, origin: str = "model", strict_families: bool = True) -> Model:
    """Parse and validate a model file's content."""
    try:
        doc = orjson.loads(data)
    except orjson.JSONDecodeError as exc:
        raise ModelError(f"{origin}: not valid JSON ({exc})") from None
    return model_from_dict(doc, origin=origin, strict_families=strict_families)


def load_model(path: str | os.PathLike[str] | None = None) -> Model:
    """Read and validate a model file; ``None`` gives the default model shipped in the package (cached)."""
    if path is None:
        return default_model()
    path = Path(path)
    try:
        if path.exists() and not path.is_file():  # a folder, or a pipe or device that would block or never end
            raise ModelError(f"{path}: not a regular file; expected a model file (JSON)")
        data = path.read_bytes()
    except FileNotFoundError:
        raise ModelError(f"{path}: no such model file") from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read the model file ({exc.strerror or exc})") from None
    return loads_model(data, origin=str(path))


def import_legacy(path: str | Path) -> Model:
    """The thesis's own model (a pickle of level tables, :mod:`packseq.markov.thesis_pickle`) as a :class:`Model`."""
    import datetime as _dt
    import hashlib

    from packseq.catalogue import CATALOGUE
    from packseq.markov.thesis_pickle import load_chain

    chain, data = load_chain(path)
    provenance = {
        "source": Path(path).name,
        "source_kind": "legacy-pickle",
        "sequences": None,
        "content_hash": "sha256:" + hashlib.sha256(data).hexdigest(),
        "packseq_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
    }
    return Model(chain, {}, provenance, tuple(CATALOGUE.keys), {}, "catalogue")


DEFAULT_MODEL_COMMAND = "packseq train ../shared/boxed/Dataset -o src/packseq/resources/default_model.json"
"""How the shipped model is (re)made, from the repository root."""


def default_model_bytes() -> bytes:
    """The shipped model file's content."""
    return resources.files("packseq.resources").joinpath(DEFAULT_MODEL).read_bytes()


@functools.cache
def default_model() -> Model:
    """The model shipped in ``packseq/resources`` (loaded once per process; treat it as read-only).

    Its families are loaded leniently: a family whose stored data this packseq's class no longer accepts
    (the model is older than a change to that family) is skipped with a warning naming the command that
    retrains the model, so the chain methods keep working. ``tests/test_modelfile.py`` loads it strictly.
    """
    resource = resources.files("packseq.resources").joinpath(DEFAULT_MODEL)
    try:
        data = resource.read_bytes()
    except (FileNotFoundError, OSError):
        raise ModelError(
            f"the default model {DEFAULT_MODEL} is missing from this packseq installation; "
            "train one with `packseq train BOXED_FOLDER -o model.json` and pass --model"
        ) from None
    origin = f"packseq/resources/{DEFAULT_MODEL} (retrain: {DEFAULT_MODEL_COMMAND})"
    return loads_model(data, origin=origin, strict_families=False)
