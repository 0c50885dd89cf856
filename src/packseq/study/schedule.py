"""Which scene each trial shows under which condition, and in what order trials are handed out.

Design (see docs/study.md, "How trials are scheduled"):

* **Blocks.** The schedule is a sequence of blocks; each block holds every condition exactly once, in a
  random order. Trials are handed out in schedule order, so at any moment the conditions' counts differ by
  at most one, and whatever drifts over the study (fatigue, experimenter, time of day) cannot favour one
  condition. A study stopped early is still balanced up to the last block.
* **Scenes.** Scenes are drawn at random without replacement and grouped ``C`` at a time (``C`` conditions).
  Each group is laid out as a ``C x C`` Latin square: row ``r`` is one block, column ``j`` one condition,
  and every condition sees every scene of the group exactly once. So, over complete squares, all conditions
  are shown exactly the same scenes: none gets the easier object sets. Within a block the scenes differ.
* **Spacing.** The ``C`` rows (blocks) of one square are spread through the study (block ``r·G + g`` for
  row ``r`` of square ``g`` out of ``G``), so the same object set comes back only every ``G`` blocks: a
  participant who judges a few consecutive trials does not see one scene twice in a row.

With ``N`` trials per condition there are ``N`` blocks and ``G = ceil(N / C)`` squares. When ``N`` is not a
multiple of ``C`` the last rows are cut short and scenes are balanced only approximately
(:attr:`Schedule.scene_balanced` is then false); conditions are always exactly balanced.
"""

from __future__ import annotations

import math
import random
import re
from collections.abc import Sequence
from dataclasses import dataclass

from packseq.planning.options import CHAIN_METHOD_NAMES, FROM_OPTIONS, canonical_method, get_method
from packseq.study.errors import StudyConfigError

__all__ = ["CHAIN_METHODS", "Condition", "Schedule", "ScheduledTrial", "make_schedule", "parse_conditions"]

CHAIN_METHODS = tuple(
    m for m in CHAIN_METHOD_NAMES if get_method(m).source == "chain" and get_method(m).max_length is FROM_OPTIONS
)
"""The registry's chain decoders whose chunk length a condition sets (``beam``, ``greedy``, ``sample``); a
model's family kinds (``model.methods``) are methods too."""

SAMPLE_SUFFIX = "-sample"
"""A condition ``METHOD-sample`` draws the method's orders (``PlanOptions.sample``)."""

# METHOD (which may itself contain hyphens, e.g. plackett-luce), then an optional -n or -K.
_NAME = re.compile(r"^([a-z][a-z0-9_]*(?:-[a-z][a-z0-9_]*)*?)(?:-(n|\d+))?$")


@dataclass(frozen=True)
class Condition:
    """One kind of order shown in the study.

    ``kind`` is ``"real"`` (the scene's human order), ``"random"`` (a uniformly random order) or
    ``"planner"`` (``Planner(model, method=method, max_length=max_length).plan(objects)``).
    """

    name: str
    kind: str
    method: str | None = None
    max_length: int | None = None
    sample: bool = False
    """``METHOD-sample``: the method's order is drawn (``PlanOptions(sample=True)``), not its most probable."""

    def to_dict(self) -> dict[str, object]:
        """JSON form stored in the study configuration (``sample`` only when set, so older configs read alike)."""
        out: dict[str, object] = {"name": self.name, "kind": self.kind, "method": self.method}
        out["max_length"] = self.max_length
        if self.sample:
            out["sample"] = True
        return out


def parse_condition(text: str, methods: Sequence[str] | None = None) -> Condition:
    """``real``, ``random``, ``METHOD`` / ``METHOD-n`` (whole order) or ``METHOD-K`` (chunks of at most K).

    ``METHOD-sample`` (``attributes-sample``, ``beam-sample-3``) is the method with ``sample=True``: its
    orders are drawn from its next-object distribution at the model's calibrated temperature.

    ``beam-n`` is the thesis's Beam-N, ``beam-3`` its Beam-3. With ``methods`` (e.g. ``model.methods``) the
    method must be one of them; without, any well-formed name is accepted and checked later.
    """
    name = text.strip().lower()
    if name in ("real", "random"):
        return Condition(name, name)
    match = _NAME.match(name)
    base = match.group(1) if match is not None else ""
    sample = base.endswith(SAMPLE_SUFFIX) and base != SAMPLE_SUFFIX[1:]
    if sample:
        base = base[: -len(SAMPLE_SUFFIX)]
    if match is None or (methods is not None and canonical_method(base) not in methods):
        known = ", ".join(m for m in (methods or CHAIN_METHODS) if m != "random")
        raise StudyConfigError(
            f"unknown condition {text!r}: expected real, random, or a planner method with an optional length "
            f"(METHOD, METHOD-n, METHOD-3, METHOD-sample) where METHOD is one of {known}"
        )
    method, suffix = canonical_method(base), match.group(2)
    max_length = None if suffix in (None, "n") else int(suffix)
    if max_length == 0:
        raise StudyConfigError(f"condition {text!r}: the maximum length must be at least 1")
    return Condition(name, "planner", method, max_length, sample)


def parse_conditions(text: str | Sequence[str], methods: Sequence[str] | None = None) -> list[Condition]:
    """A comma-separated list (or a list) of condition names, without repeats."""
    items = [t for t in (text.split(",") if isinstance(text, str) else text) if t.strip()]
    if not items:
        raise StudyConfigError("no conditions given (expected e.g. real,random,beam-n,beam-3)")
    conditions = [parse_condition(t, methods) for t in items]
    names = [c.name for c in conditions]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise StudyConfigError(f"condition listed twice: {', '.join(repeated)}")
    return conditions


@dataclass(frozen=True)
class ScheduledTrial:
    """One slot of the schedule: hand-out position, block, condition name, scene name."""

    position: int
    block: int
    condition: str
    scene: str


@dataclass(frozen=True)
class Schedule:
    """The trials in hand-out order, and whether every condition got exactly the same scenes."""

    trials: tuple[ScheduledTrial, ...]
    scene_balanced: bool
    scenes_reused: bool


def make_schedule(
    scenes: Sequence[str], conditions: Sequence[str], trials_per_condition: int, rng: random.Random
) -> Schedule:
    """Blocked, Latin-square balanced schedule of ``trials_per_condition`` trials for each condition."""
    c, n = len(conditions), trials_per_condition
    if c == 0:
        raise StudyConfigError("a study needs at least one condition")
    if n < 1:
        raise StudyConfigError(f"trials per condition must be at least 1, got {n}")
    if not scenes:
        raise StudyConfigError("no usable scenes (a scene needs at least two packed objects)")
    squares = math.ceil(n / c)
    pool = _draw_scenes(list(scenes), squares * c, rng)
    # Cyclic Latin square with shuffled rows and columns: cell (r, j) = (row[r] + col[j]) mod c.
    square_scenes = [pool[g * c : (g + 1) * c] for g in range(squares)]
    shifts = []
    for _ in range(squares):
        rows, cols = list(range(c)), list(range(c))
        rng.shuffle(rows)
        rng.shuffle(cols)
        shifts.append((rows, cols))
    trials: list[ScheduledTrial] = []
    for block in range(n):
        row, g = divmod(block, squares)
        rows, cols = shifts[g]
        cells = [(conditions[j], square_scenes[g][(rows[row] + cols[j]) % c]) for j in range(c)]
        rng.shuffle(cells)
        for condition, scene in cells:
            trials.append(ScheduledTrial(len(trials), block, condition, scene))
    return Schedule(tuple(trials), scene_balanced=n % c == 0, scenes_reused=len(set(pool)) < len(pool))


def _draw_scenes(scenes: list[str], count: int, rng: random.Random) -> list[str]:
    """``count`` scenes without replacement, starting over (reshuffled) only when all have been used."""
    out: list[str] = []
    while len(out) < count:
        batch = scenes[:]
        rng.shuffle(batch)
        out.extend(batch[: count - len(out)])
    return out
