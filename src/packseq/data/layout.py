"""The BoxED on-disk layout: file names and the patterns of folder names and object ids.

One place knows how BoxED spells things, so the reader and the test factory cannot drift apart::

    <root>/
      p<P>_s<S>/                         one scene: participant session P, scene S
        PickPlace_dataset.json           placement events in the order they happened
        initial_objects.json             objects on the table at the start (other ids than above)
        <id>_trajectory.json             one per packed object, <id> as in PickPlace_dataset.json
        main_camera_trajectory.json      headset poses (optional)
        top-down.png                     image of the initial layout (optional)
"""

from __future__ import annotations

import re

__all__ = [
    "EVENT_ID_RE",
    "INITIAL_NAME_RE",
    "SCENE_RE",
    "event_id",
    "initial_name",
    "parse_scene_name",
    "scene_name",
    "trajectory_file",
]

PICKPLACE = "PickPlace_dataset.json"
INITIAL = "initial_objects.json"
HEADSET = "main_camera_trajectory.json"
IMAGE = "top-down.png"
TRAJECTORY_SUFFIX = "_trajectory.json"

SCENE_RE = re.compile(r"^p(\d+)_s(\d+)$")
"""A scene folder name; the groups are participant and scene numbers."""

EVENT_ID_RE = re.compile(r"^(?P<name>\d{3} .+?)\(Clone\)-(?P<uid>\d+)$")
"""An id in ``PickPlace_dataset.json``: ``"017 orange(Clone)-8274"``."""

INITIAL_NAME_RE = re.compile(r"^(?P<name>\d{3} .+?)-(?P<uid>\d+)$")
"""A name in ``initial_objects.json``: ``"017 orange-23822"`` (the number is not the PickPlace uid)."""


def scene_name(participant: int, scene: int) -> str:
    """The folder name of a scene, e.g. ``"p10_s1"``."""
    return f"p{participant}_s{scene}"


def parse_scene_name(name: str) -> tuple[int, int] | None:
    """``(participant, scene)`` for a folder name, or ``None`` when it is not a scene folder."""
    match = SCENE_RE.match(name)
    return (int(match.group(1)), int(match.group(2))) if match else None


def trajectory_file(event_id: str) -> str:
    """The trajectory file name of one packed object."""
    return f"{event_id}{TRAJECTORY_SUFFIX}"


def event_id(key: str, uid: int | str) -> str:
    """The PickPlace id of an object copy, e.g. ``event_id("017 orange", 8274)``."""
    return f"{key}(Clone)-{uid}"


def initial_name(key: str, uid: int | str) -> str:
    """The initial_objects name of an object copy."""
    return f"{key}-{uid}"
