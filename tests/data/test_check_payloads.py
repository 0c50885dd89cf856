"""``packseq data check`` reads every payload: a truncated headset file or a corrupt top-down image is reported
and exits 1 (issue 19 §3); a symlink loop in the dataset folder is listed, not an internal error (issue 12 §7)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.data.payloads import check_png, unreadable_payloads
from packseq.errors import DataError
from tests.fixtures.factories import write_scene


@pytest.fixture
def root(tmp_path: Path) -> Path:
    root = tmp_path / "Dataset"
    root.mkdir()
    for scene in (1, 2, 3):
        write_scene(root, 1, scene, with_headset=True, with_image=True)
    return root


def _check(root: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> tuple[int, dict]:
    code = main(["data", "check", str(root), "--json", *extra])
    return code, json.loads(capsys.readouterr().out)


def test_a_clean_dataset_passes(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert unreadable_payloads(Dataset.open(root)) == []
    code, report = _check(root, capsys)
    assert code == 0 and report["scenes"] == 3 and report["skipped"] == []


def test_a_truncated_headset_trajectory_is_reported(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = root / "p1_s1" / "main_camera_trajectory.json"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    code, report = _check(root, capsys)
    assert code == 1 and report["scenes"] == 2
    (entry,) = report["skipped"]
    assert entry["scene"] == "p1_s1" and "main_camera_trajectory.json: truncated JSON" in entry["reason"]


@pytest.mark.parametrize("damage", ["truncate", "flip", "header"])
def test_a_corrupt_top_down_image_is_reported(root: Path, capsys: pytest.CaptureFixture[str], damage: str) -> None:
    path = root / "p1_s2" / "top-down.png"
    data = bytearray(path.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    elif damage == "flip":
        data[len(data) // 2] ^= 0xFF
    else:
        data[1:4] = b"XXX"
    path.write_bytes(bytes(data))
    with pytest.raises(DataError, match=r"top-down\.png"):
        check_png(path)  # what the check does without Pillow
    for extra in ([], ["--no-trajectories"]):
        code, report = _check(root, capsys, *extra)
        assert code == 1
        (entry,) = report["skipped"]
        assert entry["scene"] == "p1_s2" and "top-down.png" in entry["reason"] and "BytesIO" not in entry["reason"]


def test_check_png_accepts_a_real_png(root: Path) -> None:
    check_png(root / "p1_s3" / "top-down.png")


def test_an_image_that_is_a_fifo_does_not_hang(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = root / "p1_s3" / "top-down.png"
    path.unlink()
    os.mkfifo(path)
    code, report = _check(root, capsys, "--no-trajectories")
    assert code == 1
    assert "not a regular file" in report["skipped"][0]["reason"]


def test_a_symlink_loop_in_the_dataset_folder_is_listed(root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (root / "loop").symlink_to(root / "loop")
    (root / "p9_s1").symlink_to(root / "p9_s1")
    code, report = _check(root, capsys)
    assert code == 1 and report["scenes"] == 3
    reasons = {e["scene"]: e["reason"] for e in report["skipped"]}
    assert "Too many levels of symbolic links" in reasons["loop"]
    assert "Too many levels of symbolic links" in reasons["p9_s1"]
    assert main(["data", "stats", str(root)]) == 1  # strict: a loop named like a scene is one error line
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Too many levels of symbolic links" in err
