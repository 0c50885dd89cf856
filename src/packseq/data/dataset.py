"""The dataset: every scene folder under a root, opened, checked and indexed by (participant, scene).

Opening reads only the small metadata files (``PickPlace_dataset.json``, ``initial_objects.json``);
trajectories are read on first access, or all at once with :meth:`Dataset.load_trajectories`.
Every entry of the root is either loaded or listed in :attr:`Dataset.skipped` with its reason.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from packseq.data import layout
from packseq.data.reader import read_scene
from packseq.data.scene import Anomaly, Participant, Placement, Scene
from packseq.data.trajectory import Trajectory, read_trajectories
from packseq.errors import DataError

if TYPE_CHECKING:
    import pandas as pd

    from packseq.data.cache import TrajectoryCache

__all__ = ["BATCH_SCENES", "Dataset", "SkippedScene", "default_workers"]


@dataclass(frozen=True, slots=True)
class SkippedScene:
    """An entry of the dataset root that was not loaded, and why."""

    scene: str
    """Folder (or file) name under the root."""
    reason: str


def default_workers() -> int:
    """Threads for reading trajectories: file reads overlap even though parsing holds the GIL."""
    return min(4, (os.cpu_count() or 1) + 1)


class Dataset:
    """BoxED scenes under one root, in (participant, scene) order.

    >>> ds = Dataset.open("Dataset")                         # doctest: +SKIP
    >>> ds[(10, 1)].order[:2]                                # doctest: +SKIP
    ('004 sugar box', '004 sugar box')
    """

    __slots__ = ("_index", "_participants", "_scenes", "root", "skipped")

    def __init__(self, root: Path, scenes: Iterable[Scene], skipped: Iterable[SkippedScene] = ()) -> None:
        self.root = root
        self._scenes = tuple(sorted(scenes, key=lambda s: s.key))
        self._index = {s.key: s for s in self._scenes}
        self.skipped: tuple[SkippedScene, ...] = tuple(skipped)
        by_participant: dict[int, list[Scene]] = {}
        for s in self._scenes:
            by_participant.setdefault(s.participant, []).append(s)
        self._participants = tuple(Participant(p, tuple(ss)) for p, ss in by_participant.items())

    @classmethod
    def open(cls, root: str | os.PathLike[str], *, skip_invalid: bool = False) -> Dataset:
        """Open a BoxED root. Invalid scenes raise :class:`DataError`, or are skipped and listed if asked."""
        root = Path(root)
        if not root.exists():
            raise DataError("does not exist (expected a BoxED root with p<P>_s<S> scene folders)", path=root)
        if not root.is_dir():
            raise DataError("not a folder (expected a BoxED root with p<P>_s<S> scene folders)", path=root)
        scenes: list[Scene] = []
        skipped: list[SkippedScene] = []
        seen: dict[tuple[int, int], str] = {}
        for entry in sorted(os.scandir(root), key=_entry_order):
            key = layout.parse_scene_name(entry.name)
            if key is None:
                try:
                    what = "folder" if entry.is_dir() else "file"
                except OSError as exc:  # a symlink loop: listed like any other stray entry
                    skipped.append(SkippedScene(entry.name, f"cannot be followed ({exc.strerror}); not a scene"))
                    continue
                skipped.append(SkippedScene(entry.name, f"{what} name does not match p<P>_s<S>; not a scene"))
                continue
            try:
                is_dir = entry.is_dir()
                if is_dir:
                    os.stat(entry.path)  # a symlink loop or a dangling link fails here, not half-way through
            except OSError as exc:
                if not skip_invalid:
                    raise DataError(f"cannot open scene folder ({exc.strerror})", path=Path(entry.path)) from None
                skipped.append(SkippedScene(entry.name, f"cannot open scene folder ({exc.strerror})"))
                continue
            if not is_dir:
                skipped.append(SkippedScene(entry.name, "is a file, not a scene folder"))
                continue
            if key in seen:
                skipped.append(SkippedScene(entry.name, f"same participant and scene as {seen[key]!r}"))
                continue
            seen[key] = entry.name
            try:
                scenes.append(read_scene(Path(entry.path), *key))
            except DataError as exc:
                if not skip_invalid:
                    raise
                skipped.append(SkippedScene(entry.name, str(exc)))
        if not seen:
            raise DataError(_no_scenes_message(root), path=root)
        return cls(root, scenes, skipped)

    # --- container protocol -------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._scenes)

    def __iter__(self) -> Iterator[Scene]:
        return iter(self._scenes)

    def __contains__(self, key: object) -> bool:
        try:
            self[key]  # type: ignore[index]
        except KeyError:
            return False
        return True

    def __getitem__(self, key: tuple[int, int] | str) -> Scene:
        """A scene by ``(participant, scene)`` or by folder name ``"p10_s1"``."""
        lookup = layout.parse_scene_name(key) if isinstance(key, str) else key
        try:
            return self._index[lookup]  # type: ignore[index]
        except (KeyError, TypeError):
            raise KeyError(f"no scene {key!r} in {self.root}") from None

    def __repr__(self) -> str:
        skipped = f", {len(self.skipped)} skipped" if self.skipped else ""
        return f"Dataset({str(self.root)!r}, {len(self)} scenes, {len(self._participants)} participants{skipped})"

    # --- views --------------------------------------------------------------------------------------
    @property
    def scenes(self) -> tuple[Scene, ...]:
        """All scenes, in (participant, scene) order."""
        return self._scenes

    @property
    def participants(self) -> tuple[Participant, ...]:
        """Participant sessions in number order, each with its scenes."""
        return self._participants

    def participant(self, number: int) -> Participant:
        """One participant session by number."""
        for p in self._participants:
            if p.participant == number:
                return p
        raise KeyError(f"no participant {number} in {self.root}")

    def orders(self) -> list[tuple[str, ...]]:
        """Cleaned packing orders (canonical keys), one per scene, in (participant, scene) order."""
        return [s.order for s in self._scenes]

    @property
    def anomalies(self) -> tuple[Anomaly, ...]:
        """Everything odd the loader found in the loaded scenes (kept, not changed)."""
        return tuple(a for s in self._scenes for a in s.anomalies)

    def filter(self, predicate: Callable[[Scene], bool]) -> Dataset:
        """A dataset of the scenes for which ``predicate`` is true (shares the loaded caches)."""
        return Dataset(self.root, [s for s in self._scenes if predicate(s)], self.skipped)

    # --- trajectories -------------------------------------------------------------------------------
    def load_trajectories(
        self,
        *,
        skip_invalid: bool = False,
        workers: int | None = None,
        progress: Callable[[int], None] | None = None,
        strict: bool = False,
        cache: bool | TrajectoryCache = False,
    ) -> Dataset:
        """Read every object trajectory not read yet, in batches, and return the dataset.

        ``progress(n)`` is called after each batch with the number of trajectories it read. With
        ``skip_invalid``, scenes with a broken trajectory are dropped and listed in ``skipped`` of the
        returned dataset; otherwise the first :class:`DataError` is raised. ``strict=True`` parses every
        file with orjson and checks every byte (slower; see docs/data.md for what the fast path tolerates).
        ``cache=True`` (or a :class:`~packseq.data.cache.TrajectoryCache`) serves unchanged scenes from the
        binary cache and fills it (see docs/data.md); strict reads never use it.
        """
        store = _cache_for(cache, strict)
        load = functools.partial(_load_batch, strict=strict, cache=store)
        todo = [s for s in self._scenes if not s.trajectories_loaded]
        batches = [todo[i : i + BATCH_SCENES] for i in range(0, len(todo), BATCH_SCENES)]
        errors: dict[tuple[int, int], DataError] = {}
        workers = workers or default_workers()
        pool = ThreadPoolExecutor(max_workers=workers) if workers > 1 and len(batches) > 1 else None
        try:
            results = pool.map(load, batches) if pool else map(load, batches)
            for pairs in results:
                for scene, placement, result in pairs:
                    if isinstance(result, DataError):
                        errors.setdefault(scene.key, result)
                    else:
                        placement._trajectory.set(result)
                if progress is not None:
                    progress(len(pairs))
        finally:
            if pool is not None:
                pool.shutdown()
        if not errors:
            return self
        if not skip_invalid:
            raise next(iter(errors.values()))
        skipped = [*self.skipped, *(SkippedScene(self._index[k].name, str(e)) for k, e in errors.items())]
        return Dataset(self.root, [s for s in self._scenes if s.key not in errors], skipped)

    def to_frame(self, what: str | None = None) -> pd.DataFrame:
        """A pandas table of the dataset (reads trajectories where needed).

        Without ``what``: one row per cleaned placement, the 12 columns of ``packseq data export -o F``.
        ``what="placements"|"trajectories"|"headset"|"layout"``: the long-format tables of
        ``packseq data export -o DIR`` (see :mod:`packseq.data.export`), all scenes in one table.
        """
        if what is None:
            from packseq.data.frame import to_frame

            return to_frame(self)
        from packseq.data.export import table

        frame: pd.DataFrame = table(self, what).to_pandas()
        return frame


def _no_scenes_message(root: Path) -> str:
    """Says where the scenes are when the user named the folder above them (``BoxED/`` for ``BoxED/Dataset``)."""
    message = "no scene folders in it (expected p<P>_s<S> folders, e.g. BoxED's Dataset/ folder)"
    try:
        for sub in sorted(p for p in root.iterdir() if p.is_dir()):
            n = sum(1 for q in sub.iterdir() if layout.parse_scene_name(q.name) is not None and q.is_dir())
            if n:
                return f"{message}; its subfolder {sub.name}/ holds {n} scene folders: use {sub}"
    except OSError:
        pass
    return message


def _entry_order(entry: os.DirEntry[str]) -> tuple[bool, str]:
    """Canonical scene names first, so ``p1_s1`` is loaded and a stray ``p01_s1`` is the one reported."""
    key = layout.parse_scene_name(entry.name)
    return (key is None or layout.scene_name(*key) != entry.name, entry.name)


BATCH_SCENES = 16
"""Scenes per batched trajectory parse: large enough to amortise pyarrow's per-call cost, small enough
for a smooth progress bar and for two batches to overlap (one parsing outside the GIL)."""


def _cache_for(cache: bool | TrajectoryCache, strict: bool) -> TrajectoryCache | None:
    from packseq.data.cache import TrajectoryCache, disabled_by_env

    if strict or cache is False or disabled_by_env():
        return None
    return cache if isinstance(cache, TrajectoryCache) else TrajectoryCache()


def _load_batch(
    scenes: list[Scene], *, strict: bool, cache: TrajectoryCache | None = None
) -> list[tuple[Scene, Placement, Trajectory | DataError]]:
    """Read the trajectories of a few scenes in one batched parse (cached scenes from the cache)."""
    out: list[tuple[Scene, Placement, Trajectory | DataError]] = []
    keys: dict[tuple[int, int], list[list[Any]] | None] = {}
    if cache is not None:
        rest = []
        for s in scenes:
            keys[s.key] = cache.fingerprint(s)  # before reading, so a change while reading is a later miss
            cached = cache.load(s, keys[s.key])
            if cached is None:
                rest.append(s)
            else:
                out.extend((s, p, t) for p, t in zip(s.placements, cached, strict=True) if not p.trajectory_loaded)
        scenes = rest
    todo = [(s, p) for s in scenes for p in s.placements if not p.trajectory_loaded]
    results = read_trajectories([p.trajectory_path for _, p in todo], strict=strict)
    read = [(s, p, r) for (s, p), r in zip(todo, results, strict=True)]
    if cache is not None:
        by_scene: dict[tuple[int, int], list[Trajectory | DataError]] = {}
        for s, _, r in read:
            by_scene.setdefault(s.key, []).append(r)
        for s in scenes:
            got = by_scene.get(s.key, [])
            if len(got) == len(s.placements) and not any(isinstance(r, DataError) for r in got):
                cache.store(s, keys[s.key], got)  # type: ignore[arg-type]
    return out + read
