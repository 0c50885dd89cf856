"""The small immutable objects of a loaded dataset: events, placements, scenes and participants.

Metadata (orders, poses, initial layout) is read when a dataset opens; trajectories and images sit
behind :class:`~packseq.data.trajectory.Lazy` handles and are read on first access.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from packseq.data.poses import Pose
from packseq.data.trajectory import Lazy, Trajectory

if TYPE_CHECKING:
    from PIL.Image import Image

__all__ = ["Anomaly", "Event", "InitialObject", "Participant", "Placement", "Replacement", "Scene"]


@dataclass(frozen=True, slots=True, eq=False)
class Event:
    """One raw entry of ``PickPlace_dataset.json``, in file order (re-placements included)."""

    index: int
    """Position in the file, from 0."""
    id: str
    """The dataset's id, e.g. ``"017 orange(Clone)-8274"``; names the trajectory file."""
    object: str
    """Canonical catalogue key, e.g. ``"017 orange"``."""
    unique_id: str
    """The number after ``(Clone)-``; tells copies of one object apart."""
    pick: Pose
    """Gripper pose w.r.t. the object frame when grasped."""
    place: Pose
    """Placement in the box: translation box-normalised (x, z in [-1, 1], y in [0, 1]), rotation world frame."""

    def __repr__(self) -> str:
        return f"Event({self.index}, {self.id!r})"


@dataclass(frozen=True, slots=True, eq=False)
class Placement:
    """One object in the cleaned packing order: a unique id at its final placement."""

    step: int
    """Position in the cleaned order, from 0 (``scene.order[step] == placement.object``)."""
    event: int
    """Index of the raw event this placement comes from (the id's last event)."""
    id: str
    """The dataset's id, e.g. ``"017 orange(Clone)-8274"``."""
    object: str
    """Canonical catalogue key."""
    unique_id: str
    """The number that tells copies apart."""
    pick: Pose
    """Grasp pose of the final placement."""
    place: Pose
    """Final place pose (box-normalised translation)."""
    replaced: bool
    """Whether this object was placed more than once (see :class:`Replacement`)."""
    trajectory_path: Path = field(repr=False)
    """The object's ``<id>_trajectory.json``."""
    _trajectory: Lazy[Trajectory] = field(repr=False)

    @property
    def trajectory(self) -> Trajectory:
        """This object's trajectory from table to box (read on first access, then cached)."""
        return self._trajectory.get()

    @property
    def trajectory_loaded(self) -> bool:
        """Whether the trajectory has been read already."""
        return self._trajectory.loaded

    def __repr__(self) -> str:
        flag = ", replaced" if self.replaced else ""
        return f"Placement({self.step}, {self.object!r}, uid={self.unique_id}{flag})"


@dataclass(frozen=True, slots=True)
class Replacement:
    """A unique id placed more than once: the person moved an object that was already in the box."""

    id: str
    object: str
    unique_id: str
    events: tuple[int, ...]
    """Raw event indices of every placement of this id; the last one is kept in the order."""
    step: int
    """Its step in the cleaned order."""

    @property
    def count(self) -> int:
        """Extra placements beyond the first (``len(events) - 1``)."""
        return len(self.events) - 1


@dataclass(frozen=True, slots=True, eq=False)
class InitialObject:
    """One object on the table when the scene started (world frame)."""

    name: str
    """As written in ``initial_objects.json``, e.g. ``"017 orange-23822"``."""
    object: str
    """Canonical catalogue key."""
    pose: Pose

    def __repr__(self) -> str:
        return f"InitialObject({self.name!r})"


@dataclass(frozen=True, slots=True)
class Anomaly:
    """Something odd the loader found and kept (the data is not changed, only reported)."""

    scene: str
    kind: str
    """Short machine-readable tag, e.g. ``"place_out_of_range"``."""
    message: str


@dataclass(frozen=True, slots=True, eq=False)
class Scene:
    """One packed box: participant session, scene number, packing order, poses, layout."""

    participant: int
    scene: int
    path: Path
    events: tuple[Event, ...]
    """Every placement event as recorded, in file order."""
    placements: tuple[Placement, ...]
    """The cleaned placements: one per unique id, ordered by its final placement."""
    replacements: tuple[Replacement, ...]
    initial: tuple[InitialObject, ...]
    left_on_table: tuple[str, ...]
    """Objects on the table at the start that were never packed (sorted keys, with copies)."""
    anomalies: tuple[Anomaly, ...] = ()
    _headset: Lazy[Trajectory] | None = field(default=None, repr=False)
    _image: Lazy[Image] | None = field(default=None, repr=False)

    @property
    def key(self) -> tuple[int, int]:
        """``(participant, scene)``."""
        return (self.participant, self.scene)

    @property
    def name(self) -> str:
        """Folder name, e.g. ``"p10_s1"``."""
        return f"p{self.participant}_s{self.scene}"

    @property
    def order(self) -> tuple[str, ...]:
        """The cleaned packing order as canonical keys."""
        return tuple(p.object for p in self.placements)

    @property
    def raw_order(self) -> tuple[str, ...]:
        """Object keys of every raw event, re-placements included."""
        return tuple(e.object for e in self.events)

    @property
    def start_ms(self) -> int:
        """First sample of any object trajectory (reads trajectories)."""
        return min(p.trajectory.start_ms for p in self.placements)

    @property
    def end_ms(self) -> int:
        """Last sample of any object trajectory (reads trajectories)."""
        return max(p.trajectory.end_ms for p in self.placements)

    @property
    def duration_s(self) -> float:
        """Seconds from the first sample of any object trajectory to the last sample of any."""
        if not self.placements:
            return 0.0
        return (self.end_ms - self.start_ms) / 1000.0

    @property
    def has_headset(self) -> bool:
        """Whether ``main_camera_trajectory.json`` exists (no parsing)."""
        return self._headset is not None

    @property
    def has_image(self) -> bool:
        """Whether ``top-down.png`` exists (no decoding)."""
        return self._image is not None

    @property
    def headset_trajectory(self) -> Trajectory | None:
        """Headset poses, or ``None`` when the file is absent (read on first access)."""
        return self._headset.get() if self._headset is not None else None

    @property
    def image(self) -> Image | None:
        """The top-down image of the initial layout as a PIL image, or ``None`` when absent."""
        return self._image.get() if self._image is not None else None

    @property
    def trajectories_loaded(self) -> bool:
        """Whether every object trajectory has been read."""
        return all(p.trajectory_loaded for p in self.placements)

    def __len__(self) -> int:
        return len(self.placements)

    def __iter__(self) -> Iterator[Placement]:
        return iter(self.placements)

    def __getitem__(self, step: int) -> Placement:
        return self.placements[step]

    def __repr__(self) -> str:
        extra = f", {len(self.replacements)} re-placed" if self.replacements else ""
        left = f", {len(self.left_on_table)} left on table" if self.left_on_table else ""
        return f"Scene({self.name}, {len(self.placements)} objects{extra}{left})"


@dataclass(frozen=True, slots=True, eq=False)
class Participant:
    """One participant session and its scenes, in scene order."""

    participant: int
    scenes: tuple[Scene, ...]

    def __len__(self) -> int:
        return len(self.scenes)

    def __iter__(self) -> Iterator[Scene]:
        return iter(self.scenes)

    def __getitem__(self, scene: int) -> Scene:
        for s in self.scenes:
            if s.scene == scene:
                return s
        raise KeyError(f"participant {self.participant} has no scene {scene}")

    def orders(self) -> list[tuple[str, ...]]:
        """Cleaned packing orders of this participant's scenes."""
        return [s.order for s in self.scenes]

    def __repr__(self) -> str:
        return f"Participant({self.participant}, {len(self.scenes)} scenes)"
