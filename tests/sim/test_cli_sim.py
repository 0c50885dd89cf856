"""``packseq sim run | replay | compare`` on a synthetic dataset: results, one-line errors, files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

from packseq.cli.main import main
from tests.fixtures.factories import write_dataset


@pytest.fixture(scope="module")
def ds(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("sim") / "ds", participants=3, scenes_per_participant=2, seed=5)


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_run_replays_a_scene_and_reports_every_object(ds: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from packseq.data import Dataset

    scene = next(s for s in Dataset.open(ds) if s.name == "p1_s1")
    code, out, err = _run(capsys, "sim", "run", str(ds), "p1_s1", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert [o["object"] for o in doc["objects"]] == [p.object for p in scene.placements]
    assert {o["source"] for o in doc["objects"]} == {"recorded"}
    assert {o["release"] for o in doc["objects"]} <= {"kept", "slid", "lifted"}  # recorded poses: moved the least
    assert doc["success"] == (doc["at_rest"] and doc["inside"] == doc["n_objects"])


def test_run_with_a_method_plans_the_order_and_asks_the_policy(ds: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(capsys, "sim", "run", str(ds), "p1_s1", "--method", "heavy-first", "--json")
    assert code == 0, err
    doc = json.loads(out)
    from packseq.catalogue.attributes import load_attributes

    masses = [load_attributes()[o["object"]].mass_g for o in doc["objects"]]
    assert masses == sorted(masses, reverse=True)
    # --placements auto: the packaged default model carries a placement section, so its poses are used
    assert {o["source"] for o in doc["objects"]} == {"model"}
    assert {o["release"] for o in doc["objects"]} == {"dropped"}


def test_run_with_a_named_heuristic_uses_it_for_every_pose(ds: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(
        capsys, "sim", "run", str(ds), "p1_s1", "--method", "heavy-first", "--placements", "lowest-spot", "--json"
    )
    assert code == 0, err
    doc = json.loads(out)
    assert {o["source"] for o in doc["objects"]} == {"lowest-spot"}
    assert {o["release"] for o in doc["objects"]} == {"dropped"}


def test_compare_gives_a_row_per_method_and_skips_an_unknown_one_in_a_line(
    ds: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    figure = tmp_path / "compare.png"
    code, out, err = _run(
        capsys,
        "sim",
        "compare",
        str(ds),
        "--methods",
        "human,heavy-first,no-such-method",
        "--scenes",
        "p1_s1,p2_s1",
        "--figure",
        str(figure),
        "--json",
        "--no-progress",
    )
    assert code == 0, err
    doc = json.loads(out)
    assert list(doc["methods"]) == ["human", "heavy-first"]
    assert "no-such-method" in doc["skipped"]
    for row in doc["methods"].values():
        assert row["episodes"] == 2 and row["errors"] == 0
        assert 0 <= row["success"]["mean"] <= 1 and row["success"]["ci95"][0] <= row["success"]["mean"]
    assert figure.stat().st_size > 1000
    code, out, err = _run(capsys, "sim", "compare", str(ds), "--methods", "human,nope", "--scenes", "p1_s1")
    assert code == 0 and err.count("\n") == 1 and err.startswith("skipped nope:")


def test_replay_runs_over_processes(ds: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(capsys, "sim", "replay", str(ds), "--jobs", "2", "--json", "--no-progress")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["scenes"] == len(doc["episodes"]) == 6
    assert all(e["error"] is None for e in doc["episodes"])


def test_images_are_written(ds: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    image = tmp_path / "box.png"
    code, _, err = _run(capsys, "sim", "run", str(ds), "p1_s1", "--image", str(image))
    assert code == 0, err
    for path in (image, tmp_path / "box-top.png"):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--method", "no-such-method"], "unknown method"),
        (["--placements", "nowhere"], "unknown placement policy"),
        (["--video", "out.avi"], ".gif or .mp4"),
    ],
)
def test_bad_options_are_one_line(
    ds: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str, tmp_path: Path, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = _run(capsys, "sim", "run", str(ds), "p1_s1", *extra)
    assert code == 1 and err.count("\n") == 1 and message in err, err


def test_an_unknown_scene_and_a_broken_mesh_folder_are_one_line(
    ds: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    code, _, err = _run(capsys, "sim", "run", str(ds), "p9_s9")
    assert code == 1 and err.count("\n") == 1 and "no scene 'p9_s9'" in err
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    code, _, err = _run(capsys, "sim", "run", str(ds), "p1_s1", "--meshes", str(meshes))
    assert code == 1 and err.count("\n") == 1 and ".obj" in err, err


def test_a_pose_file_outside_the_box_is_one_line(ds: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    poses = tmp_path / "poses.json"
    poses.write_text(json.dumps([{"object": "apple", "position": [1.0, 0.0, 0.0], "quaternion": [0, 0, 0, 1]}]))
    code, _, err = _run(capsys, "sim", "run", str(ds), "p1_s1", "--placements", str(poses))
    assert code == 1 and err.count("\n") == 1 and "outside the box" in err


@pytest.fixture(scope="module")
def broken_ds(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two good scenes and one whose first placeRotation is not 3x3."""
    from tests.fixtures.factories import write_scene

    root = write_dataset(tmp_path_factory.mktemp("sim-broken") / "ds", participants=1, scenes_per_participant=2, seed=3)
    write_scene(root, 2, 1, broken="bad_rotation")
    return root


READS_EVERY_SCENE = [
    ["replay", "--no-progress"],
    ["compare", "--methods", "human", "--no-progress"],
    ["run", "p1_s1"],
    ["run", "p1_s1", "--method", "heavy-first", "--placements", "learned"],
]
"""sim commands that read the whole dataset folder, so a broken scene anywhere reaches them."""


@pytest.mark.parametrize("argv", READS_EVERY_SCENE)
def test_a_broken_scene_is_a_one_line_error_naming_the_file_and_field(
    broken_ds: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    code, _, err = _run(capsys, "sim", argv[0], str(broken_ds), *argv[1:])
    assert code == 1 and err.count("\n") == 1 and err.startswith("error:"), err
    assert "p2_s1" in err and "PickPlace_dataset.json" in err and "placeRotation" in err, err


@pytest.mark.parametrize("argv", READS_EVERY_SCENE)
def test_skip_invalid_skips_a_broken_scene_and_says_so(
    broken_ds: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    code, out, err = _run(capsys, "sim", argv[0], str(broken_ds), *argv[1:], "--skip-invalid", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert [s["scene"] for s in doc["skipped_scenes"]] == ["p2_s1"]
    assert "placeRotation" in doc["skipped_scenes"][0]["reason"]
    assert "skipped p2_s1:" in err
    if argv[0] == "replay":
        assert sorted(e["name"] for e in doc["episodes"]) == ["p1_s1", "p1_s2"]
    if argv[0] == "compare":
        assert doc["scenes"] == 2 and doc["skipped"] == {}  # the methods' key keeps its meaning


def test_a_pose_file_defines_the_objects_so_a_method_with_it_is_refused(
    ds: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    poses = tmp_path / "poses.json"
    poses.write_text(json.dumps([{"object": "apple", "position": [0.0, 0.05, 0.0], "quaternion": [0, 0, 0, 1]}]))
    code, _, err = _run(capsys, "sim", "run", str(ds), "p1_s1", "--placements", str(poses), "--method", "heavy-first")
    assert code == 1 and err.count("\n") == 1 and "--method" in err and "defines the objects" in err, err
    code, out, err = _run(capsys, "sim", "run", str(ds), "p1_s1", "--placements", str(poses), "--json")
    assert code == 0, err
    assert [o["object"] for o in json.loads(out)["objects"]] == ["013 apple"]  # the file's objects, not the scene's


def test_an_unknown_object_in_a_pose_file_names_the_file_and_entry(
    ds: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    poses = tmp_path / "poses.json"
    entry = {"position": [0.0, 0.05, 0.0], "quaternion": [0, 0, 0, 1]}
    poses.write_text(json.dumps([{"object": "apple", **entry}, {"object": "flux capacitor", **entry}]))
    code, _, err = _run(capsys, "sim", "run", str(ds), "p1_s1", "--placements", str(poses))
    assert code == 1 and err.count("\n") == 1, err
    assert f"--placements {poses}: entry 1" in err and "flux capacitor" in err, err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--snap", "0.02", "--method", "heavy-first"], "--snap applies to recorded poses only"),
        (["--snap", "0.02", "--placements", "lowest-spot"], "--snap applies to recorded poses only"),
        (["--image", "box.jpg"], "unknown output extension '.jpg'; expected one of .png"),
        (["--image", "box"], "unknown output extension '(none)'"),
    ],
)
def test_options_that_would_be_ignored_or_mislabelled_are_refused(
    ds: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str, tmp_path: Path, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = _run(capsys, "sim", "run", str(ds), "p1_s1", *extra)
    assert code == 1 and err.count("\n") == 1 and message in err, err
    assert not list(tmp_path.iterdir())


def test_a_snap_replay_still_runs(ds: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _run(capsys, "sim", "run", str(ds), "p1_s1", "--snap", "0.02", "--json")
    assert code == 0, err
    assert {o["source"] for o in json.loads(out)["objects"]} == {"recorded"}


def test_compare_figure_writes_the_format_its_extension_names(
    ds: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    argv = ["sim", "compare", str(ds), "--methods", "human", "--scenes", "p1_s1", "--no-progress"]
    code, _, err = _run(capsys, *argv, "--figure", str(tmp_path / "table.bmp"))
    assert code == 1 and err.count("\n") == 1 and "unknown output extension '.bmp'" in err, err
    assert not (tmp_path / "table.bmp").exists()
    code, _, err = _run(capsys, *argv, "--figure", str(tmp_path / "table.svg"), "--json")
    assert code == 0, err
    assert b"<svg" in (tmp_path / "table.svg").read_bytes()[:500]


def test_the_image_help_names_the_top_file_it_writes(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "sim", "run", "--help")
    assert code == 0 and "box-top.png" in " ".join(out.split())
