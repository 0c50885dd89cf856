"""Synthetic BoxED scenes written in the exact on-disk layout, for tests of every module.

    write_scene(root, 1, 1, order=["013 apple", "017 orange", "017 orange"], left_on_table=["011 banana"])
    write_scene(root, 1, 2, order=["003 cracker box", "013 apple"], replace=[0])   # cracker box placed again last
    write_scene(root, 2, 1, order=["013 apple"], broken="truncated_json")
    write_dataset(root)                                  # a small, varied, valid dataset
    write_dataset(root, scenes=[{"participant": 1, "scene": 1, "order": [...]}, ...])

Names go through the catalogue, so ``"apple"`` works as well as ``"013 apple"``. Timing is exact:
every raw event takes ``seconds_per_object`` seconds, samples are 50 ms apart, the first sample is at
``t0_ms``, so a scene with ``n`` events lasts exactly ``n * seconds_per_object`` seconds.
"""

from __future__ import annotations

import json
import random
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from packseq.catalogue import CATALOGUE, resolve
from packseq.data import layout

BROKEN_KINDS = (
    "truncated_json",  # PickPlace_dataset.json cut in half
    "missing_file",  # PickPlace_dataset.json absent
    "missing_initial",  # initial_objects.json absent
    "missing_trajectory",  # the first placement's trajectory file absent
    "truncated_trajectory",  # the first placement's trajectory file cut in half
    "wrong_type",  # placeTranslation of event 0 is a string
    "wrong_shape",  # pickTranslation of event 0 has 2 numbers
    "bad_rotation",  # placeRotation of event 0 is 2x3
    "bad_trajectory_rotation",  # one trajectory sample's rotation is 2x2
    "bad_id",  # event 0's id does not follow '<num> <name>(Clone)-<uid>'
    "unknown_object",  # event 0 is an object not in the catalogue
    "not_a_list",  # PickPlace_dataset.json is an object, not a list
    "missing_key",  # event 0 has no placeRotation
)
"""Every kind of damage :func:`write_scene` can apply."""

OPEN_TIME_KINDS = tuple(k for k in BROKEN_KINDS if k not in ("truncated_trajectory", "bad_trajectory_rotation"))
"""Damage detected by ``Dataset.open``; the other kinds show when trajectories are read."""

SAMPLE_MS = 50
IDENTITY = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


def write_scene(
    root: str | Path,
    participant: int,
    scene: int,
    *,
    order: Sequence[str] = ("003 cracker box", "013 apple", "012 strawberry"),
    left_on_table: Sequence[str] = (),
    replace: Sequence[int] = (),
    with_headset: bool = False,
    with_image: bool = False,
    broken: str | None = None,
    t0_ms: int = 1000,
    seconds_per_object: float = 4.0,
    seed: int | None = None,
    places: Sequence[tuple[Sequence[float], Sequence[Sequence[float]]] | None] | None = None,
) -> Path:
    """Write one scene folder ``root/p<participant>_s<scene>`` and return its path.

    ``order`` lists the physical objects in the order they are first placed (repeat a name for copies:
    each copy gets its own unique id and trajectory). ``replace`` lists indices into ``order`` whose
    object is placed once more at the end of the scene (repeat an index to re-place it twice), so
    ``order=[A, B], replace=[0]`` records events A B A and cleans to the order B A. ``places`` gives, per entry
    of ``order``, ``(placeTranslation, placeRotation)`` (world rotation; ``None`` keeps the random pose) for
    the first placement event of that object.
    """
    if broken is not None and broken not in BROKEN_KINDS:
        raise ValueError(f"unknown broken kind {broken!r}; expected one of {BROKEN_KINDS}")
    rng = random.Random(seed if seed is not None else participant * 1000 + scene)
    keys = [resolve(n) for n in order]
    left = [resolve(n) for n in left_on_table]
    for i in replace:
        if not 0 <= i < len(keys):
            raise ValueError(f"replace index {i} is outside order (0..{len(keys) - 1})")
    folder = Path(root) / layout.scene_name(participant, scene)
    folder.mkdir(parents=True, exist_ok=True)

    uids = rng.sample(range(1000, 99999), len(keys) + len(left))
    ids = [layout.event_id(k, u) for k, u in zip(keys, uids, strict=False)]
    sequence = list(range(len(keys))) + list(replace)  # raw events as indices into keys
    slot_ms = round(seconds_per_object * 1000)

    events = [_event(ids[i], rng) for i in sequence]
    for i, given in enumerate(places or ()):
        if given is not None:
            events[i]["placeTranslation"] = [float(v) for v in given[0]]
            events[i]["placeRotation"] = [[float(v) for v in row] for row in given[1]]
    slots: dict[int, list[int]] = {}
    for slot, i in enumerate(sequence):
        slots.setdefault(i, []).append(slot)
    trajectories = {}
    for i, ident in enumerate(ids[: len(keys)]):
        start = t0_ms + slots[i][0] * slot_ms
        end = t0_ms + (slots[i][-1] + 1) * slot_ms
        trajectories[ident] = _trajectory(start, end, rng)

    initial_keys = keys + left
    rng.shuffle(initial_keys)
    initial = [
        {
            "name": layout.initial_name(k, u),
            "rotation": IDENTITY,
            "translation": [round(rng.uniform(1.0, 2.0), 4), 0.72, round(rng.uniform(-1.0, -0.5), 4)],
        }
        for k, u in zip(initial_keys, rng.sample(range(20000, 30000), len(initial_keys)), strict=True)
    ]

    _apply_event_damage(broken, events)
    _write(folder / layout.PICKPLACE, {"not": "a list"} if broken == "not_a_list" else events)
    _write(folder / layout.INITIAL, initial)
    for ident, samples in trajectories.items():
        if broken == "bad_trajectory_rotation" and ident == ids[0]:
            samples[len(samples) // 2]["rotation"] = [[1.0, 0.0], [0.0, 1.0]]
        _write(folder / layout.trajectory_file(ident), samples)
    if with_headset:
        _write(folder / layout.HEADSET, _trajectory(0, t0_ms + len(sequence) * slot_ms + 500, rng))
    if with_image:
        _write_png(folder / layout.IMAGE)

    if broken == "truncated_json":
        _truncate(folder / layout.PICKPLACE)
    elif broken == "missing_file":
        (folder / layout.PICKPLACE).unlink()
    elif broken == "missing_initial":
        (folder / layout.INITIAL).unlink()
    elif broken == "missing_trajectory" and ids:
        (folder / layout.trajectory_file(ids[0])).unlink()
    elif broken == "truncated_trajectory" and ids:
        _truncate(folder / layout.trajectory_file(ids[0]))
    return folder


def write_dataset(
    root: str | Path,
    scenes: Sequence[Mapping[str, Any]] | Mapping[tuple[int, int], Mapping[str, Any]] | None = None,
    *,
    participants: int = 3,
    scenes_per_participant: int = 3,
    seed: int = 0,
) -> Path:
    """Write many scenes under ``root`` and return ``root``.

    ``scenes`` is a list of :func:`write_scene` keyword dicts (each with ``participant`` and ``scene``)
    or a mapping ``{(participant, scene): kwargs}``. Without it, writes ``participants x
    scenes_per_participant`` valid scenes whose orders follow a loose heavy-to-fragile pattern (so
    order models have something to learn), with copies, re-placements and objects left on the table.
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    for spec in _specs(scenes, participants, scenes_per_participant, seed):
        spec = dict(spec)
        write_scene(root, spec.pop("participant"), spec.pop("scene"), **spec)
    return root


def heavy_to_fragile_order(rng: random.Random, n: int) -> list[str]:
    """A plausible order: a random subset of the catalogue sorted roughly from sturdy to fragile."""
    rank = {k: i for i, k in enumerate(FRAGILITY)}
    chosen = rng.sample(list(FRAGILITY), n)
    return sorted(chosen, key=lambda k: rank[k] + rng.uniform(-2.5, 2.5))


FRAGILITY = (
    "021 bleach cleanser",
    "003 cracker box",
    "004 sugar box",
    "006 mustard bottle",
    "002 masterchef can",
    "005 tomato soup can",
    "010 potted meat can",
    "008 pudding box",
    "007 tuna fish can",
    "025 mug",
    "103 toothpaste",
    "057 racquetball",
    "058 golf ball",
    "011 banana",
    "013 apple",
    "017 orange",
    "016 pear",
    "014 lemon",
    "018 plum",
    "015 peach",
    "102 toothbrush",
    "101 bread",
    "100 half egg carton",
    "012 strawberry",
)
"""All 24 catalogue keys, roughly from sturdy/heavy to fragile (a judgement, only for synthetic data)."""
assert sorted(FRAGILITY) == sorted(CATALOGUE.keys)


def _specs(
    scenes: Sequence[Mapping[str, Any]] | Mapping[tuple[int, int], Mapping[str, Any]] | None,
    participants: int,
    per_participant: int,
    seed: int,
) -> Iterable[Mapping[str, Any]]:
    if isinstance(scenes, Mapping):
        return [{"participant": p, "scene": s, **kw} for (p, s), kw in scenes.items()]
    if scenes is not None:
        return scenes
    rng = random.Random(seed)
    out = []
    for p in range(1, participants + 1):
        for s in range(1, per_participant + 1):
            order = heavy_to_fragile_order(rng, rng.randint(4, 9))
            if rng.random() < 0.4:
                order.insert(rng.randrange(len(order) + 1), order[rng.randrange(len(order))])  # a copy
            replace = [rng.randrange(len(order))] if rng.random() < 0.3 else []
            spare = [k for k in FRAGILITY if k not in order]
            left = [rng.choice(spare)] if rng.random() < 0.3 else []
            out.append(
                {
                    "participant": p,
                    "scene": s,
                    "order": order,
                    "replace": replace,
                    "left_on_table": left,
                    "seed": rng.randrange(10**9),
                }
            )
    return out


def _event(ident: str, rng: random.Random) -> dict[str, Any]:
    return {
        "id": ident,
        "pickRotation": IDENTITY,
        "pickTranslation": [round(rng.uniform(-0.02, 0.02), 6), 4.437317e-05, 0.17],
        "placeRotation": IDENTITY,
        "placeTranslation": [
            round(rng.uniform(-0.9, 0.9), 6),
            round(rng.uniform(0.0, 0.8), 6),
            round(rng.uniform(-0.9, 0.9), 6),
        ],
    }


def _trajectory(start_ms: int, end_ms: int, rng: random.Random) -> list[dict[str, Any]]:
    x, z = rng.uniform(1.0, 2.0), rng.uniform(-1.0, -0.5)
    stamps = [*range(start_ms, end_ms, SAMPLE_MS), end_ms]
    n = len(stamps)
    return [
        {
            "timeStamp": t,
            "rotation": IDENTITY,
            "translation": [round(x - k / n, 6), round(0.72 + 0.1 * k / n, 6), round(z + k / (2 * n), 6)],
        }
        for k, t in enumerate(stamps)
    ]


def _apply_event_damage(broken: str | None, events: list[dict[str, Any]]) -> None:
    if not events or broken is None:
        return
    first = events[0]
    if broken == "wrong_type":
        first["placeTranslation"] = "0.1, 0.2, 0.3"
    elif broken == "wrong_shape":
        first["pickTranslation"] = [0.0, 0.1]
    elif broken == "bad_rotation":
        first["placeRotation"] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    elif broken == "bad_id":
        first["id"] = first["id"].replace("(Clone)-", "#")
    elif broken == "unknown_object":
        first["id"] = "999 teapot(Clone)-1"
    elif broken == "missing_key":
        del first["placeRotation"]


def _write(path: Path, data: Any) -> None:
    """JSON as Unity writes it: indented, with ``E-05`` style exponents."""
    text = json.dumps(data, indent=2)
    path.write_text(text.replace("e-0", "E-0"), encoding="utf-8")


def _truncate(path: Path) -> None:
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])


def _write_png(path: Path) -> None:
    from PIL import Image

    Image.new("RGB", (8, 6), (200, 180, 150)).save(path)
