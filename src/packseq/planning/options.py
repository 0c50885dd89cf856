"""Every planning option in one place: :class:`PlanOptions` and the method registry.

The CLI options, the service's request schema, the service itself, the Python client and the
:class:`~packseq.planning.planner.Planner` are all built from what is declared here, so a default or a bound
is written once. A method name means one thing everywhere (case-insensitive): ``beam`` is Algorithm 4.1
with chunks of ``max_length`` (3 unless set), ``beam-3`` / ``beam-n`` are the thesis's two conditions with
the chunk length fixed, and every order-model family stored in a model file is a method too.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Final, Literal

from packseq.errors import InputError
from packseq.markov.decoding import DEFAULT_BEAM_WIDTH, DEFAULT_TEMPERATURE

__all__ = [
    "CHAIN_METHOD_NAMES",
    "DEFAULT_MAX_LENGTH",
    "DEFAULT_STACK_HEIGHT",
    "FROM_OPTIONS",
    "Method",
    "PlanOptions",
    "canonical_method",
    "get_method",
    "method_help",
    "methods_for",
]

DEFAULT_MAX_LENGTH: Final = 3
"""Longest chunk of one prediction: 3 is the thesis's Beam-3 (§4.3.3)."""

DEFAULT_STACK_HEIGHT: Final = 0.8
"""Box-normalised height at or above which a placement counts as topping a stack (see docs/planning.md).

In BoxED a placement followed by one at least 0.4 box heights lower (the next object starts again lower,
beside the stack) sits at a median height of 0.80; above 0.8 such a drop follows 34% of placements, below it
6%. Checked against the data by ``tests/planning/test_planner_realdata.py``.
"""

MAX_BEAM_WIDTH: Final = 64
MAX_CHUNK: Final = 10_000
MAX_TEMPERATURE: Final = 100.0
MAX_STACK_HEIGHT: Final = 5.0
MAX_SEED: Final = 2**63 - 1


# --- the method registry ---------------------------------------------------------------------------------


class _FromOptions:
    def __repr__(self) -> str:
        return "FROM_OPTIONS"


FROM_OPTIONS: Final = _FromOptions()
"""A method's chunk length is the ``max_length`` option (rather than fixed by the method)."""


@dataclass(frozen=True)
class Method:
    """What a method name means: what produces the order, whether it is deterministic, its chunk-length rule."""

    name: str
    source: Literal["chain", "family", "random"]
    """``chain``: a decoder over the Markov chain; ``family``: an order-model family of the model file;
    ``random``: a uniform shuffle."""
    decoder: Literal["beam", "greedy", "sample"] | None = None
    deterministic: bool = True
    """Same objects and options, same answer (the service caches such answers); a seed makes any method so."""
    max_length: int | _FromOptions | None = FROM_OPTIONS
    help: str = ""

    def chunk_length(self, options: PlanOptions) -> int | None:
        """The chunk length this method plans with under ``options`` (None = one chunk, no limit)."""
        return options.max_length if isinstance(self.max_length, _FromOptions) else self.max_length

    def is_deterministic(self, options: PlanOptions) -> bool:
        """Whether these options always give the same answer (``sample`` draws unless a seed fixes them)."""
        if options.seed is not None:
            return True
        return self.deterministic and not (options.sample and self.source != "random")

    def samples(self, options: PlanOptions) -> bool:
        """Whether this method draws its order (``sample`` and ``random`` always; any other with ``sample``)."""
        return options.sample or self.decoder == "sample" or self.source == "random"


_CHAIN_METHODS: Final = (
    Method("beam", "chain", "beam", help="Algorithm 4.1 beam search, chunks of --max-length (3 = Beam-3)"),
    Method("greedy", "chain", "greedy", help="the most probable next object at each step of the chain"),
    Method("random", "random", deterministic=False, help="a uniformly random order (the thesis's Random)"),
    Method("sample", "chain", "sample", deterministic=False, help="draws from the chain at --temperature"),
    Method("beam-3", "chain", "beam", max_length=3, help="the thesis's Beam-3: beam search, chunks of 3"),
    Method("beam-n", "chain", "beam", max_length=None, help="the thesis's Beam-N: one beam-search chunk"),
)
_BY_NAME: Final = {m.name: m for m in _CHAIN_METHODS}
CHAIN_METHOD_NAMES: Final = tuple(_BY_NAME)
"""Methods every model has (they need only the chain); family kinds are methods too."""

_ALIASES: Final = {"beam3": "beam-3", "beam_3": "beam-3", "beamn": "beam-n", "beam_n": "beam-n", "uniform": "random"}


def canonical_method(name: str) -> str:
    """The registry's spelling of a method name: case and surrounding blanks ignored, aliases resolved."""
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"method must be a non-empty name, got {name!r}")
    key = name.strip().lower()
    return _ALIASES.get(key, key)


def _family_method(kind: str) -> Method:
    return Method(kind, "family", help=f"the {kind!r} order-model family of the model file")


def get_method(name: str, families: Iterable[str] = ()) -> Method:
    """The method called ``name`` among the chain methods and the given family kinds; unknown names raise."""
    key = canonical_method(name)
    if key in _BY_NAME:
        return _BY_NAME[key]
    kinds = sorted(families)
    if key in kinds:
        return _family_method(key)
    raise InputError(f"unknown method {name!r}; expected one of {', '.join([*CHAIN_METHOD_NAMES, *kinds])}")


def methods_for(model: Any) -> list[str]:
    """Every method a model can plan with: the chain methods, then its families (sorted)."""
    families = sorted(k for k in (getattr(model, "families", None) or {}) if k not in _BY_NAME)
    return [*CHAIN_METHOD_NAMES, *families]


def method_help(families: Iterable[str] = ()) -> str:
    """One line per method, for help texts."""
    lines = [f"{m.name}: {m.help}" for m in _CHAIN_METHODS]
    lines += [f"{k}: {_family_method(k).help}" for k in sorted(families)]
    return "; ".join(lines)


# --- the options -----------------------------------------------------------------------------------------


def _meta(help: str, **bounds: Any) -> dict[str, Any]:
    return {"help": help, **bounds}


@dataclass(frozen=True)
class PlanOptions:
    """How to order objects; defaults defined here once, validated once, errors naming the field.

    ``max_length=0`` means no limit, like ``None`` (the command line's spelling). ``method=None`` takes the
    model's default (``attributes`` when the model has it, else ``beam``).
    """

    method: str | None = field(
        default=None,
        metadata=_meta(
            "attributes (the default when the model has it), beam, beam-3, beam-n, greedy, sample, random, or "
            "another model family stored in the model file (position, precedence, plackett-luce, vmm); any case."
        ),
    )
    beam_width: int = field(
        default=DEFAULT_BEAM_WIDTH, metadata=_meta("Beams kept by beam search.", ge=1, le=MAX_BEAM_WIDTH)
    )
    max_length: int | None = field(
        default=DEFAULT_MAX_LENGTH,
        metadata=_meta(
            "Longest chunk (3 = Beam-3, as in the thesis); 0 or none = no limit (Beam-N).", ge=0, le=MAX_CHUNK
        ),
    )
    seed: int | None = field(
        default=None, metadata=_meta("Seed for random draws (random, sample, --sample).", ge=0, le=MAX_SEED)
    )
    sample: bool = field(
        default=False,
        metadata=_meta(
            "Draw the order step by step from the method's next-object distribution at --temperature instead of "
            "taking the most probable (any chain or family method; an order a person might pack, not the typical one)."
        ),
    )
    temperature: float | None = field(
        default=None,
        metadata=_meta(
            f"Temperature for sampling: above 1 flatter, below 1 sharper; none = the temperature the model file "
            f"calibrated for the method ({DEFAULT_TEMPERATURE:g} when it has none).",
            gt=0.0,
            le=MAX_TEMPERATURE,
        ),
    )
    stack_height: float = field(
        default=DEFAULT_STACK_HEIGHT,
        metadata=_meta(
            "A placement at or above this box-normalised height tops a stack: the next chunk is predicted afresh "
            "(stack detection). Above 1 disables it in practice.",
            gt=0.0,
            le=MAX_STACK_HEIGHT,
        ),
    )

    def __post_init__(self) -> None:
        if self.method is not None:
            object.__setattr__(self, "method", canonical_method(self.method))
        object.__setattr__(self, "beam_width", _int(self.beam_width, "beam_width"))
        if self.max_length is not None:
            object.__setattr__(self, "max_length", _int(self.max_length, "max_length") or None)
        if self.seed is not None:
            object.__setattr__(self, "seed", _int(self.seed, "seed"))
        if not isinstance(self.sample, bool):
            raise InputError(f"sample must be true or false, got {self.sample!r}")
        if self.temperature is not None:
            object.__setattr__(self, "temperature", _number(self.temperature, "temperature"))
        object.__setattr__(self, "stack_height", _number(self.stack_height, "stack_height"))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def field_info(cls, name: str) -> tuple[Any, dict[str, Any]]:
        """``(default, metadata)`` of one option: what the CLI and the request schema are built from."""
        for f in dataclasses.fields(cls):
            if f.name == name:
                return f.default, dict(f.metadata)
        raise KeyError(name)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, where: str = "options") -> PlanOptions:
        """Options from a JSON object (a ``--batch`` line, a study condition); unknown keys are an error."""
        unknown = sorted(set(values) - set(cls.names()))
        if unknown:
            raise InputError(f"{where}: unknown option {unknown[0]!r}; expected {', '.join(cls.names())}")
        return cls(**dict(values))

    def replace(self, **changes: Any) -> PlanOptions:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def temperature_for(self, model: Any, key: str) -> float:
        """The sampling temperature: the given one, else the model's calibrated one for ``key`` (a family kind,
        or ``chain`` for every chain decoder), else 1."""
        if self.temperature is not None:
            return self.temperature
        stored = (getattr(model, "temperatures", None) or {}).get(key)
        return float(stored) if stored is not None else DEFAULT_TEMPERATURE

    def method_for(self, model: Any) -> Method:
        """The method these options name for ``model`` (its default when none is named)."""
        name = self.method if self.method is not None else model.default_method
        return get_method(name, getattr(model, "families", None) or ())


def _bounds(name: str) -> dict[str, Any]:
    return PlanOptions.field_info(name)[1]


def _int(value: Any, name: str) -> int:
    b = _bounds(name)
    if isinstance(value, bool) or (not isinstance(value, int) and not (hasattr(value, "__index__"))):
        raise InputError(f"{name} must be an integer in [{b['ge']}, {b['le']}], got {value!r}")
    number = int(value)
    if not b["ge"] <= number <= b["le"]:
        raise InputError(f"{name} must be an integer in [{b['ge']}, {b['le']}], got {value!r}")
    return number


def _number(value: Any, name: str) -> float:
    b = _bounds(name)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{name} must be a number in ({b['gt']}, {b['le']}], got {value!r}")
    number = float(value)
    if not math.isfinite(number) or not b["gt"] < number <= b["le"]:
        raise InputError(f"{name} must be a number in ({b['gt']}, {b['le']}], got {value!r}")
    return number
