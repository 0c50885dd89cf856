"""A ``--placements`` file of poses: read, checked against the box, refused in one line when wrong."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from packseq.errors import InputError, UnknownObjectError
from packseq.sim.episode import load_poses


def _write(tmp_path: Path, doc: object) -> Path:
    path = tmp_path / "poses.json"
    path.write_text(json.dumps(doc))
    return path


def test_a_pose_file_gives_the_order_and_the_poses(tmp_path: Path) -> None:
    doc = [
        {"object": "cracker box", "position": [0.05, 0.1, 0.0], "quaternion": [0, 0, 0, 1]},
        {"object": "013", "position": [-0.1, 0.02, 0.05], "quaternion": [0, 0.7071068, 0, 0.7071068]},
    ]
    poses = load_poses(_write(tmp_path, doc), {})
    assert poses.objects == ["003 cracker box", "013 apple"]
    position, rotation = poses.pose(1, "013 apple", None)  # type: ignore[arg-type]
    assert position == pytest.approx([-0.1, 0.02, 0.05])
    assert rotation @ np.array([1.0, 0, 0]) == pytest.approx([0, 0, -1.0], abs=1e-6)


@pytest.mark.parametrize(
    ("entry", "error", "message"),
    [
        ({"object": "apple", "position": [0.5, 0.02, 0.0], "quaternion": [0, 0, 0, 1]}, InputError, "outside the box"),
        ({"object": "apple", "position": [0.0, 0.02], "quaternion": [0, 0, 0, 1]}, InputError, "three finite"),
        ({"object": "apple", "position": [0.0, 0.02, 0.0], "quaternion": [0, 0, 0, 2]}, InputError, "unit quaternion"),
        ({"object": "apple", "position": [0.0, 0.02, 0.0]}, InputError, "'quaternion'"),
        (
            {"object": "flux capacitor", "position": [0, 0, 0], "quaternion": [0, 0, 0, 1]},
            UnknownObjectError,
            "entry 0: unknown object 'flux",
        ),
    ],
)
def test_a_bad_entry_is_one_error_naming_it(tmp_path: Path, entry: dict, error: type, message: str) -> None:
    with pytest.raises(error, match=message) as info:
        load_poses(_write(tmp_path, [entry]), {})
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("position", "axes"),
    [
        ([0.0, -0.2, 0.0], "in y "),
        ([0.0, 1.0, 0.0], "in y "),
        ([0.5, 0.05, 0.5], "in x and z "),
        ([0.5, -0.2, 0.0], "in x and y "),
    ],
)
def test_outside_the_box_names_the_failed_coordinates_and_every_range(
    tmp_path: Path, position: list[float], axes: str
) -> None:
    entry = {"object": "apple", "position": position, "quaternion": [0, 0, 0, 1]}
    with pytest.raises(InputError, match="outside the box") as info:
        load_poses(_write(tmp_path, [entry]), {})
    message = str(info.value)
    assert axes in message and "|x| <=" in message and "|z| <=" in message and "<= y <=" in message, message


def test_a_file_that_is_not_json_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "poses.json"
    path.write_text("{not json")
    with pytest.raises(InputError, match="not valid JSON"):
        load_poses(path, {})
