"""The object-attribute catalogue: physical properties of objects, each value with its source.

The attribute order model describes an object by its mass, size, shape class, rigidity and fragility, so it
can place objects it never saw in training. The file shipped with packseq
(``packseq/resources/object_attributes.json``) covers the 24 BoxED objects; a user file can add others.

Format (JSON)::

    {"schema": "packseq-object-attributes/1",
     "classes": {"shape": [...], "rigidity": [...], "fragility": {"0": "...", ...}},
     "sources": {"calli2015": "full citation", ...},
     "objects": [{"name": "003 cracker box",
                  "mass_g": {"value": 411, "source": "calli2015"},
                  "dimensions_mm": {"value": [164.0, 213.4, 71.8], "source": "dope-bbox"},
                  "volume_cm3": {"value": 2257, "source": "...", "se": 68},      (optional)
                  "shape": {"value": "box", "source": "judgement: cuboid package"},
                  "rigidity": {"value": "semi-rigid", "source": "judgement: ..."},
                  "fragility": {"value": 1, "source": "judgement: ..."}}]}

Every ``source`` is either a key of ``sources`` (a published or derived figure) or ``"judgement: <reason>"``,
so a number can never silently lose its provenance. Names that the BoxED catalogue knows are stored under
their canonical key (``"cracker box"`` becomes ``"003 cracker box"``); any other name is kept exactly.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from packseq.catalogue import CATALOGUE
from packseq.errors import DataError, UnknownObjectError

__all__ = [
    "BOXED_BOX_M",
    "BOXED_FILL",
    "FIELDS",
    "AttributeTable",
    "ObjectAttributes",
    "default_path",
    "estimate_volumes",
    "load_attributes",
    "parse_attributes",
]

SCHEMA = "packseq-object-attributes/1"
JUDGEMENT = "judgement:"
FIELDS = ("mass_g", "dimensions_mm", "shape", "rigidity", "fragility")
"""Fields every object must have (``volume_cm3`` is optional; without it the bounding-box volume is used)."""


@dataclass(frozen=True, slots=True)
class ObjectAttributes:
    """One object's properties and where each came from."""

    name: str
    mass_g: float
    dimensions_mm: tuple[float, float, float]
    shape: str
    rigidity: str
    fragility: int
    sources: Mapping[str, str]
    """Field name -> source text (a citation from the file's ``sources``, or ``"judgement: ..."``)."""
    volume_cm3: float | None = None
    """An explicit volume; ``None`` means the bounding-box volume of ``dimensions_mm``."""

    @property
    def volume(self) -> float:
        """Volume in cm³: the explicit figure when given, else the bounding box."""
        if self.volume_cm3 is not None:
            return self.volume_cm3
        a, b, c = self.dimensions_mm
        return a * b * c / 1000.0

    def to_dict(self) -> dict[str, Any]:
        """Plain values (no sources), as stored inside a fitted model."""
        return {
            "mass_g": self.mass_g,
            "dimensions_mm": list(self.dimensions_mm),
            "volume_cm3": self.volume_cm3,
            "shape": self.shape,
            "rigidity": self.rigidity,
            "fragility": self.fragility,
        }


@dataclass(frozen=True)
class AttributeTable:
    """Every object of one attribute file, plus the class vocabularies it declares."""

    objects: Mapping[str, ObjectAttributes]
    shapes: tuple[str, ...]
    rigidities: tuple[str, ...]
    fragilities: tuple[int, ...]
    path: str = "<memory>"

    def __len__(self) -> int:
        return len(self.objects)

    def __iter__(self) -> Iterator[ObjectAttributes]:
        return iter(self.objects.values())

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and self.key(name) is not None

    def key(self, name: str) -> str | None:
        """The table's key for ``name``: exact match first, then the BoxED catalogue's canonical key."""
        if name in self.objects:
            return name
        if name in CATALOGUE:
            canonical = CATALOGUE.resolve(name)
            if canonical in self.objects:
                return canonical
        return None

    def __getitem__(self, name: str) -> ObjectAttributes:
        key = self.key(name)
        if key is None:
            import difflib

            close = difflib.get_close_matches(name, list(self.objects), n=3, cutoff=0.5)
            raise UnknownObjectError(name, close, where=f"attribute file {self.path}")
        return self.objects[key]


def default_path() -> Path:
    """The attribute file shipped with packseq."""
    return Path(str(resources.files("packseq").joinpath("resources/object_attributes.json")))


def load_attributes(path: str | Path | None = None) -> AttributeTable:
    """Read and validate an attribute file (``None`` = the shipped one); errors name the file and field."""
    where = default_path() if path is None else Path(path)
    try:
        text = where.read_text(encoding="utf-8")
    except OSError as exc:
        raise DataError(f"cannot read the attribute file ({exc.strerror or exc})", path=where) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})", path=where) from None
    return parse_attributes(data, path=str(where))


def parse_attributes(data: Any, *, path: str = "<memory>") -> AttributeTable:
    """Validate an already-parsed attribute document (see the module docstring for the format)."""

    def fail(field: str, message: str) -> DataError:
        return DataError(message, path=path, field=field)

    if not isinstance(data, dict):
        raise fail("<root>", f"expected a JSON object with 'objects', got {type(data).__name__}")
    schema = data.get("schema", SCHEMA)
    if schema != SCHEMA:
        raise fail("schema", f"unsupported schema {schema!r}; expected {SCHEMA!r}")
    classes = data.get("classes")
    if not isinstance(classes, dict):
        raise fail("classes", "expected an object declaring 'shape', 'rigidity' and 'fragility' classes")
    shapes = _string_list(classes.get("shape"), "classes.shape", fail)
    rigidities = _string_list(classes.get("rigidity"), "classes.rigidity", fail)
    fragility_decl = classes.get("fragility")
    if not isinstance(fragility_decl, dict) or not fragility_decl:
        raise fail("classes.fragility", "expected an object mapping each fragility level (an integer) to its meaning")
    try:
        fragilities = tuple(sorted(int(k) for k in fragility_decl))
    except ValueError:
        raise fail("classes.fragility", f"levels must be integers, got {sorted(fragility_decl)}") from None
    sources = data.get("sources", {})
    if not isinstance(sources, dict) or not all(isinstance(v, str) and v.strip() for v in sources.values()):
        raise fail("sources", "expected an object mapping source keys to citation text")
    entries = data.get("objects")
    if not isinstance(entries, list) or not entries:
        raise fail("objects", "expected a non-empty list of objects")

    objects: dict[str, ObjectAttributes] = {}
    for i, entry in enumerate(entries):
        at = f"objects[{i}]"
        if not isinstance(entry, dict):
            raise fail(at, f"expected an object, got {type(entry).__name__}")
        name = entry.get("name")
        if not isinstance(name, str) or not name.strip():
            raise fail(f"{at}.name", f"expected a non-empty string, got {name!r}")
        key = CATALOGUE.resolve(name) if name in CATALOGUE else name
        at = f"objects[{i}] ({key})"
        if key in objects:
            raise fail(f"{at}.name", f"{name!r} describes {key!r} a second time")
        missing = [f for f in FIELDS if f not in entry]
        if missing:
            raise fail(f"{at}.{missing[0]}", f"missing field(s) {missing}; every object needs {list(FIELDS)}")
        values: dict[str, Any] = {}
        cited: dict[str, str] = {}
        for field in (*FIELDS, "volume_cm3"):
            if field not in entry:
                continue
            item = entry[field]
            if not isinstance(item, dict) or "value" not in item or "source" not in item:
                raise fail(f"{at}.{field}", 'expected {"value": ..., "source": ...}')
            cited[field] = _source(item["source"], sources, f"{at}.{field}.source", fail)
            values[field] = item["value"]
        objects[key] = ObjectAttributes(
            name=key,
            mass_g=_positive(values["mass_g"], f"{at}.mass_g.value", fail),
            dimensions_mm=_dimensions(values["dimensions_mm"], f"{at}.dimensions_mm.value", fail),
            shape=_member(values["shape"], shapes, f"{at}.shape.value", fail),
            rigidity=_member(values["rigidity"], rigidities, f"{at}.rigidity.value", fail),
            fragility=_fragility(values["fragility"], fragilities, f"{at}.fragility.value", fail),
            sources=cited,
            volume_cm3=(
                _positive(values["volume_cm3"], f"{at}.volume_cm3.value", fail) if "volume_cm3" in values else None
            ),
        )
    return AttributeTable(objects, shapes, rigidities, fragilities, path)


def _string_list(value: Any, field: str, fail: Any) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
        raise fail(field, f"expected a non-empty list of class names, got {value!r}")
    if len(set(value)) != len(value):
        raise fail(field, f"class names must be unique, got {value!r}")
    return tuple(value)


def _source(value: Any, sources: Mapping[str, str], field: str, fail: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise fail(field, f"expected a source key or 'judgement: <reason>', got {value!r}")
    if value.startswith(JUDGEMENT):
        if not value[len(JUDGEMENT) :].strip():
            raise fail(field, "a judgement must give its reason after 'judgement:'")
        return value
    if value not in sources:
        raise fail(field, f"unknown source {value!r}; expected one of {sorted(sources)} or 'judgement: <reason>'")
    return f"{value}: {sources[value]}"


def _number(value: Any, field: str, fail: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise fail(field, f"expected a finite number, got {value!r}")
    return float(value)


def _positive(value: Any, field: str, fail: Any) -> float:
    number = _number(value, field, fail)
    if number <= 0:
        raise fail(field, f"expected a positive number, got {value!r}")
    return number


def _dimensions(value: Any, field: str, fail: Any) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise fail(field, f"expected three side lengths [a, b, c] in mm, got {value!r}")
    a, b, c = (_positive(v, field, fail) for v in value)
    return (a, b, c)


def _member(value: Any, allowed: tuple[str, ...], field: str, fail: Any) -> str:
    if value not in allowed:
        raise fail(field, f"expected one of the declared classes {list(allowed)}, got {value!r}")
    return str(value)


def _fragility(value: Any, allowed: tuple[int, ...], field: str, fail: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value not in allowed:
        raise fail(field, f"expected one of the declared fragility levels {list(allowed)}, got {value!r}")
    return int(value)


BOXED_BOX_M = (0.345987, 0.227554, 0.1637639)
"""Inner size of the BoxED box in metres (width, length, height), as carried over from the Unity code into
the public packing simulator GitHub ``NunoDuarte/herb`` (``environment/physics0/simulator/packingGame.py``)."""

BOXED_FILL = 0.8
"""Middle of the thesis's scene-generation rule: a scene's bounding-box volumes sum to 70-90% of the box."""


def estimate_volumes(
    initial_sets: Sequence[Sequence[str]], *, box_m: Sequence[float] = BOXED_BOX_M, fill: float = BOXED_FILL
) -> dict[str, tuple[float, float]]:
    """Bounding-box volume of each object (cm³) and its standard error, from how scenes were generated.

    BoxED drew each scene's objects so that their bounding-box volumes sum to 70-90% of the box (thesis
    §4.1.1). Reading every scene's initial objects as one equation ``sum(copies * volume) = fill * box``, the
    least-squares solution estimates the volumes of the objects *as the VR assets were sized*, with no
    information from the packing orders. The standard error treats the scene totals as uniform on the
    70-90% band around ``fill``. It ignores that a generator which rejects draws ties a scene's slack to its
    composition; on simulated scenes this overstates the smallest objects by up to about 100 cm³, which is why
    the shipped file uses an estimate only where it is at least twice its standard error. Only ratios matter
    to the attribute model (it uses standardised log volume).
    """
    names = sorted({o for s in initial_sets for o in s})
    if not names:
        return {}
    col = {n: j for j, n in enumerate(names)}
    design = np.zeros((len(initial_sets), len(names)))
    for i, objects in enumerate(initial_sets):
        for o in objects:
            design[i, col[o]] += 1.0
    box = float(np.prod(box_m)) * 1e6
    solution, *_ = np.linalg.lstsq(design, np.full(len(initial_sets), fill * box), rcond=None)
    spread = (0.2 * box) ** 2 / 12.0
    se = np.sqrt(np.diag(spread * np.linalg.pinv(design.T @ design)))
    return {n: (float(solution[j]), float(se[j])) for n, j in col.items()}
