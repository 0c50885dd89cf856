"""PackingSequencer.cs run under Mono against a real ``packseq serve``: Unity itself is replaced by
tests/clients/unity_runtime/ (coroutines, GameObjects with child renderers, UnityWebRequest over
HttpWebRequest, JsonUtility), the script is the shipped file. Each scenario is a separate process printing
what happened (tests/clients/unity_episode.cs); the answers are checked against the planner.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import httpx
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from packseq.catalogue import resolve
from packseq.planning.planner import Planner
from tests.clients.test_unity_scripts import ROOT, SCRIPTS, _compile, _tool
from tests.fixtures.server_support import ServerProcess, make_model, write_model

RUNTIME = sorted((ROOT / "tests" / "clients" / "unity_runtime").glob("*.cs"))
DRIVER = ROOT / "tests" / "clients" / "unity_episode.cs"
TABLE = ["003 cracker box(Clone)", "banana", "mug", "sugar box"]  # the driver's objects, in order


@pytest.fixture(scope="module")
def episode(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("episode")
    exe, _ = _compile(tmp, *SCRIPTS, *RUNTIME, DRIVER, library=False)
    mono = _tool("mono")
    model = write_model(tmp / "model.json")
    with ServerProcess("--model", str(model), "--session-idle", "1") as server:

        def run(scenario: str) -> list[list[str]]:
            done = subprocess.run([mono, str(exe), server.url, scenario], capture_output=True, text=True, timeout=180)
            assert done.returncode == 0, done.stdout + done.stderr
            return [line.split("\t") for line in done.stdout.splitlines()]

        yield run, server


def _key(name: str) -> str:
    return resolve(name.replace("(Clone)", ""))


def _check_against_the_planner(lines: list[list[str]]) -> None:
    """After each placement, the last `next` shown is the planner's, and next[0] is the object highlighted."""
    reference = Planner(make_model(), method="beam").start([_key(n) for n in TABLE])
    shown: list[list[str]] = [[]]
    expected: list[list[str]] = [list(reference.next)]
    for line in lines:
        if line[0] == "placed":
            reference.placed(_key(line[1]), float(line[2]))
            expected.append(list(reference.next))
            shown.append([])
        elif line[0] == "next":
            next_ = [k for k in line[1].split(",") if k]
            shown[-1].append(next_)
            tinted = [t.split("/")[0] for t in line[3].split(",") if t]
            if next_ and tinted:  # an object already in the box is not highlighted
                assert [_key(t) for t in tinted] == [next_[0]], line
    # the queue scenario places before the first answer: that group shows two states, the last one counts
    assert [group[-1] for group in shown if group] == [e for e, group in zip(expected, shown, strict=True) if group]
    assert ["finished"] in lines and expected[-1] == []


def test_an_episode_with_a_placement_before_the_session_exists(episode) -> None:
    run, _ = episode
    lines = run("queue")
    assert lines[0] == ["placed", "banana", "0.2"]  # reported before the POST /v1/sessions answer was read
    assert [line[0] for line in lines[:3]] == ["placed", "next", "next"]
    # the cracker box's mesh is on a child object: that child's renderer is tinted
    assert lines[1][3] == "003 cracker box(Clone)/cracker mesh"
    assert not any(line[0] == "error" for line in lines), lines
    _check_against_the_planner(lines)


def test_an_expired_session_is_recreated_and_replayed(episode) -> None:
    run, _ = episode
    lines = run("expiry")
    warnings = [line[1] for line in lines if line[0] == "warning"]
    assert any("expired" in w and "replaying 1 placements" in w for w in warnings), lines
    assert not any(line[0] == "error" for line in lines), lines
    _check_against_the_planner(lines)  # as if the session had never expired


def test_heights_are_null_without_a_box(episode) -> None:
    run, server = episode
    lines = run("nullheight")
    session = [line[1] for line in lines if line[0] == "session"][-1]
    state = httpx.get(f"{server.url}/v1/sessions/{session}").json()
    no_pose = {"position": None, "quaternion": None}  # sendPose is off by default
    assert state["placed"] == [
        {"object": "003 cracker box", "height": None, **no_pose},
        {"object": "025 mug", "height": 0.3, **no_pose},
    ]
    assert state["options"]["method"] == "beam" and state["options"]["stack_height"] == 0.8


def test_the_runtime_has_the_stubs_surface() -> None:
    """The runtime stands in for the same API as the compile stubs (so the episode runs what CI compiles)."""
    import re

    def members(paths: list[Path]) -> set[str]:
        text = "\n".join(p.read_text() for p in paths)
        return set(re.findall(r"public (?:static |sealed |readonly )*[\w<>\[\],.?]+ (\w+)[ ({;]", text))

    stubs = members(sorted((ROOT / "clients" / "unity" / "stubs").glob("*.cs")))
    assert stubs <= members(RUNTIME), stubs - members(RUNTIME)


# --- poses: moveToSuggestion and suggestionMarker, against the packaged default model (it has a placement section)


@pytest.fixture(scope="module")
def posed(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("posed")
    exe, _ = _compile(tmp, *SCRIPTS, *RUNTIME, DRIVER, library=False)
    mono = _tool("mono")
    with ServerProcess() as server:
        # the first suggestion of a fresh server loads the placement model: not inside the script's 5 s timeout
        warm = httpx.post(f"{server.url}/v1/sessions", json={"objects": [_key(n) for n in TABLE]}, timeout=120)
        assert warm.status_code == 201 and warm.json()["suggestion"] is not None, warm.text

        def run(scenario: str) -> list[list[str]]:
            done = subprocess.run([mono, str(exe), server.url, scenario], capture_output=True, text=True, timeout=180)
            assert done.returncode == 0, done.stdout + done.stderr
            return [line.split("\t") for line in done.stdout.splitlines()]

        yield run


def _floats(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.split(",")])


def _same_rotation(a: np.ndarray, b: np.ndarray) -> bool:
    return float((Rotation.from_quat(a).inv() * Rotation.from_quat(b)).magnitude()) < 1e-4


def test_move_to_suggestion_puts_each_object_at_its_pose_in_a_moved_tilted_box(posed) -> None:
    lines = posed("move")
    assert not any(line[0] in ("error", "warning") for line in lines), lines
    assert ["finished"] in lines
    box = next(line for line in lines if line[0] == "box")
    box_at, box_turn, floor_y = _floats(box[1]), Rotation.from_quat(_floats(box[2])), float(box[3])

    def world(position: np.ndarray, quaternion: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The box frame is the box's local frame with its floor at local y = boxFloorY (docs/unity.md)."""
        at = box_at + box_turn.apply(position + np.array([0.0, floor_y, 0.0]))
        return at, (box_turn * Rotation.from_quat(quaternion)).as_quat()

    suggested: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    firsts = [line[1].split(",")[0] for line in lines if line[0] == "next" and line[1]]
    for line in (x for x in lines if x[0] == "suggestion"):
        at, turn = world(_floats(line[2]), _floats(line[3]))
        # the marker is at the suggested pose of next[0] before anyone hears of it
        assert line[4] == "marker" and line[7] == "True", line
        assert np.allclose(_floats(line[5]), at, atol=1e-5) and _same_rotation(_floats(line[6]), turn), line
        suggested[line[1]] = (at, turn)
    assert [x[1] for x in lines if x[0] == "suggestion"] == firsts  # one suggestion per next[0], in order
    assert sorted(suggested) == sorted(_key(n) for n in TABLE)
    assert ["marker_end", "False"] in lines  # nothing left to suggest: hidden

    poses = [line for line in lines if line[0] == "pose"]
    assert len(poses) == len(TABLE)
    for _, name, position, quaternion, kinematic, velocity, spin in poses:
        at, turn = suggested[_key(name)]
        assert np.allclose(_floats(position), at, atol=1e-5), (name, position, at)
        assert _same_rotation(_floats(quaternion), turn), (name, quaternion, turn)
        # not where a frame mix-up would put it (the suggestion read as world coordinates)
        assert np.linalg.norm(_floats(position) - at) < 1e-4 < np.linalg.norm(at - box_at)
        assert kinematic == "True" and velocity == spin == "0,0,0", name  # stopped, and kept where it was put


def _moved_nothing(lines: list[list[str]], warning: str) -> None:
    """One warning for two answers (two chances to move), no object touched, the marker hidden."""
    warnings = [line[1] for line in lines if line[0] == "warning"]
    assert len(warnings) == 1 and warning in warnings[0], lines
    assert not any(line[0] == "error" for line in lines), lines
    assert len([line for line in lines if line[0] == "next"]) == 2
    assert ["finished"] not in lines and ["marker_end", "False"] in lines
    poses = [line for line in lines if line[0] == "pose"]
    assert len(poses) == len(TABLE)
    for line in poses:
        assert line[2:] == ["0,0,0", "0,0,0,1", "False", "0,-1,0", "0.5,0,0"], line  # untouched


def test_move_to_suggestion_without_a_box_warns_once_and_moves_nothing(posed) -> None:
    lines = posed("movenobox")
    assert len([line for line in lines if line[0] == "suggestion"]) == 2  # the server did suggest
    _moved_nothing(lines, "needs the box")


def test_move_to_suggestion_without_suggestions_warns_once_and_moves_nothing(episode) -> None:
    run, _ = episode  # its model has no placement section
    lines = run("move")
    assert not any(line[0] == "suggestion" for line in lines)
    _moved_nothing(lines, "suggests no pose for 003 cracker box")
