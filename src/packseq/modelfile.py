"""Versioned JSON model files: the chain, every order-model family, the vocabulary and provenance.

``train_model`` fits the chain and every registered family (:func:`packseq.models.available`) on the same
sequences; ``save_model`` / ``load_model`` write and read the file described in docs/model-format.md, and
``load_model(None)`` returns the default model shipped inside the package (trained by ``packseq train`` on
BoxED). Loading validates everything and names the field that is wrong, e.g.
``model.json: chain.transitions[12][4]: expected a number in [0.0, 1.0], got 1.5``.

A family kind this packseq does not know (a file written by a newer version, or by a plug-in that is not
installed) is skipped with a warning and kept verbatim, so saving the model again does not lose it.
"""

from __future__ import annotations

import datetime as _dt
import functools
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import orjson

from packseq import __version__
from packseq.catalogue import CATALOGUE, START, resolve, resolve_in_vocabulary
from packseq.chain import MarkovChain
from packseq.errors import ModelError, PackseqError, UnknownObjectError
from packseq.mining import Encoded, count_support
from packseq.models.base import OrderModel
from packseq.sequences import SequenceSource, content_hash

FORMAT = "packseq-model"
SCHEMA_VERSION = 1
"""Bumped whenever the file layout changes incompatibly; this packseq reads versions up to this one."""

CHAIN_METHODS = ("beam", "greedy", "random", "sample")
"""Planner methods that use the chain (every registered family kind is a method too)."""

METHOD_ALIASES: dict[str, int | None] = {"beam-3": 3, "beam-n": None}
"""The thesis's two conditions by name: beam search with chunks of 3 (Beam-3) or unlimited (Beam-N)."""

PREFERRED_METHOD = "attributes"
"""The default method when the model has it: it ties the best whole-order baseline, predicts the next object
best and is the only one that places objects never seen in training (docs/models.md); else ``beam``."""

DEFAULT_MODEL = "default_model.json"


@dataclass(eq=False)
class Model:
    """Everything ``packseq predict`` / ``plan`` need, as stored in one model file."""

    chain: MarkovChain
    families: dict[str, OrderModel] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    vocabulary: tuple[str, ...] = ()
    """Every object seen in training (pruned ones included), sorted."""
    options: dict[str, Any] = field(default_factory=dict)
    """Training options: ``min_support``, ``self_loops`` and the family options."""
    names: str = "vocabulary"
    """``"catalogue"``: names resolve through the BoxED catalogue; ``"vocabulary"``: through the vocabulary."""
    unknown_families: dict[str, Any] = field(default_factory=dict)
    """Families of kinds this packseq does not know, kept verbatim so re-saving loses nothing."""
    placement: Any = None
    """The learned placement model (``packseq.placement.LearnedPlacement``), or ``None`` (section ``placement``)."""

    @property
    def methods(self) -> list[str]:
        """Every value ``Planner(method=...)`` accepts for this model."""
        return [*CHAIN_METHODS, *METHOD_ALIASES, *sorted(self.families)]

    @property
    def default_method(self) -> str:
        """``attributes`` when this model has that family, else the thesis's ``beam``."""
        return PREFERRED_METHOD if PREFERRED_METHOD in self.families else "beam"

    def resolve(self, name: str) -> str:
        """The model's spelling of ``name``: canonical catalogue key, or vocabulary entry.

        For a catalogue model any catalogue object resolves, trained on or not. For either kind of model a
        name that does not resolve is still accepted, as given, when a family says it knows it (a family
        may define ``knows(name) -> bool``, e.g. one that describes objects by attributes).
        """
        if self.names == "catalogue":
            cache = self.__dict__.setdefault("_resolved", {})
            key = cache.get(name)
            if key is None:
                try:
                    key = resolve(name)
                except UnknownObjectError:
                    if self._family_knows(name):
                        return name
                    raise
                if len(cache) < 10_000:
                    cache[name] = key
            return key
        known = self.__dict__.get("_known")
        if known is None or len(known) != len(self.vocabulary):
            known = self.__dict__["_known"] = frozenset(self.vocabulary)
        if name in known:
            return name
        try:
            return resolve_in_vocabulary(name, self.vocabulary)
        except UnknownObjectError:
            if self._family_knows(name):
                return name
            raise

    def _family_knows(self, name: str) -> bool:
        """Whether a family describes ``name`` although training never saw it (e.g. by its attributes)."""
        for family in self.families.values():
            knows = getattr(family, "knows", None)
            if callable(knows) and knows(name):
                return True
        return False

    def __repr__(self) -> str:
        source = self.provenance.get("source", "?")
        families = sorted(self.families)
        return f"Model({len(self.vocabulary)} objects, {self.chain!r}, families={families}, source={source!r})"


def _names_mode(vocabulary: Sequence[str], kind: str) -> str:
    if kind in ("boxed", "legacy-pickle"):
        return "catalogue"
    keys = set(CATALOGUE.keys)
    return "catalogue" if vocabulary and all(v in keys for v in vocabulary) else "vocabulary"


def train_model(
    sequences: Sequence[Sequence[str]] | SequenceSource | Encoded,
    *,
    min_support: float = 0.032,
    self_loops: bool = True,
    source: str | SequenceSource = "sequences",
    families: Sequence[str] | None = None,
    **family_options: Any,
) -> Model:
    """Fit the chain and the families (all registered ones, or those named in ``families``).

    ``family_options`` (e.g. ``attributes=path``) go to every family's ``fit``. A family that refuses to fit
    (raises a :class:`PackseqError`) is left out with a warning, and the reason is recorded under
    ``provenance["families_skipped"]``.
    """
    from packseq import models

    if isinstance(sequences, SequenceSource):
        source = sequences
    elif isinstance(sequences, Encoded):
        source = SequenceSource(None, str(source), "sequences", encoded=sequences)
    else:
        source = SequenceSource([tuple(s) for s in sequences], str(getattr(source, "name", source)), "sequences")
    table = count_support(source.encoded)
    if not table.n_sequences:
        raise ModelError(f"cannot train on {source.name!r}: it holds no non-empty sequence")
    chain = MarkovChain.fit(table, min_support=min_support, self_loops=self_loops)
    kinds = models.available() if families is None else list(families)
    seqs = [s for s in source.sequences if s] if kinds else []
    fitted: dict[str, OrderModel] = {}
    skipped: dict[str, str] = {}
    for k in kinds:
        if k in CHAIN_METHODS:
            raise ModelError(f"family kind {k!r} clashes with a chain method ({', '.join(CHAIN_METHODS)})")
        try:
            fitted[k] = models.get(k).fit(seqs, **family_options)
        except PackseqError as exc:
            if families is not None:
                raise
            skipped[k] = str(exc)
            warnings.warn(f"model family {k!r} not trained: {exc}", stacklevel=2)
    vocabulary = chain.vocabulary
    kind = source.kind
    provenance: dict[str, Any] = {
        "source": source.name,
        "source_kind": kind,
        "sequences": table.n_sequences,
        "content_hash": content_hash(source),
        "packseq_version": __version__,
        "created": _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
    }
    if skipped:
        provenance["families_skipped"] = skipped
    options = {"min_support": min_support, "self_loops": self_loops, **_jsonable_options(family_options)}
    return Model(chain, fitted, provenance, vocabulary, options, _names_mode(vocabulary, kind))


def _jsonable_options(options: Mapping[str, Any]) -> dict[str, Any]:
    return {k: (str(v) if isinstance(v, Path) else v) for k, v in options.items()}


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
        raise ModelError(f"format: expected {FORMAT!r}, got {doc.get('format')!r} (is this a packseq model file?)")
    version = doc.get("schema_version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise ModelError(f"schema_version: expected a positive integer, got {version!r}")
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
        raise ModelError(f"vocabulary: {dup!r} is listed twice")
    names = doc.get("names", "vocabulary")
    if names not in ("catalogue", "vocabulary"):
        raise ModelError(f"names: expected 'catalogue' or 'vocabulary', got {names!r}")
    for key in ("options", "provenance", "families"):
        if not isinstance(doc.get(key, {}), Mapping):
            raise ModelError(f"{key}: expected an object, got {type(doc[key]).__name__}")
    chain = MarkovChain.from_dict(doc["chain"], where="chain")
    known = set(vocabulary)
    for i, state in enumerate(chain.states[1:], start=1):
        if state not in known:
            raise ModelError(f"chain.states[{i}]: {state!r} is not in the vocabulary")
    if START in known:
        raise ModelError(f"vocabulary: {START!r} is a state, not an object")
    families: dict[str, OrderModel] = {}
    unknown: dict[str, Any] = {}
    registered = set(models.available())
    for kind, data in (doc.get("families") or {}).items():
        if kind not in registered:
            warnings.warn(
                f"model family {kind!r} is not known to packseq {__version__} (known: "
                f"{', '.join(sorted(registered)) or 'none'}); it is kept in the file but cannot be used",
                stacklevel=3,
            )
            unknown[kind] = data
            continue
        if not isinstance(data, Mapping):
            raise ModelError(f"families[{kind!r}]: expected an object, got {type(data).__name__}")
        try:
            try:
                families[kind] = models.get(kind).from_dict(dict(data))
            except ModelError as exc:
                raise ModelError(f"families[{kind!r}]: {exc}") from None
            except (KeyError, TypeError, ValueError, IndexError) as exc:
                raise ModelError(f"families[{kind!r}]: invalid ({type(exc).__name__}: {exc})") from None
        except ModelError as exc:
            if strict_families:
                raise
            warnings.warn(f"{origin}: {exc}; family {kind!r} skipped", stacklevel=3)
            unknown[kind] = data
    placement = None
    if doc.get("placement") is not None:
        from packseq.placement.section import section_from_dict

        try:
            placement = section_from_dict(doc["placement"])
        except ModelError as exc:
            if strict_families:
                raise
            warnings.warn(f"{origin}: {exc}; the placement section is skipped", stacklevel=3)
    return Model(
        chain=chain,
        families=families,
        provenance=dict(doc.get("provenance") or {}),
        vocabulary=tuple(vocabulary),
        options=dict(doc.get("options") or {}),
        names=names,
        unknown_families=unknown,
        placement=placement,
    )


def loads_model(data: bytes | str, *, origin: str = "model", strict_families: bool = True) -> Model:
    """Parse and validate a model file's content."""
    try:
        doc = orjson.loads(data)
    except orjson.JSONDecodeError as exc:
        raise ModelError(f"{origin}: not valid JSON ({exc})") from None
    return model_from_dict(doc, origin=origin, strict_families=strict_families)


def load_model(path: str | Path | None = None) -> Model:
    """Read and validate a model file; ``None`` gives the default model shipped in the package (cached)."""
    if path is None:
        return default_model()
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ModelError(f"{path}: no such model file") from None
    except OSError as exc:
        raise ModelError(f"{path}: cannot read the model file ({exc.strerror or exc})") from None
    return loads_model(data, origin=str(path))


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
