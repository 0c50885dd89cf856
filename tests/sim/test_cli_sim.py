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
