"""``packseq view``: the saved .rrd, read back with Rerun's own reader, against the scene's files."""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.data.scene import Scene
from tests.fixtures.factories import write_dataset, write_scene

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def read_rrd(path: Path) -> tuple[set[str], dict[str, int], dict[str, tuple[int, int]], set[str]]:
    """Entity paths, Transform3D rows per entity, time range (ms) per entity, entities logged static."""
    import pyarrow as pa

    paths: set[str] = set()
    poses: dict[str, int] = defaultdict(int)
    ranges: dict[str, tuple[int, int]] = {}
    static: set[str] = set()
    for chunk in RrdReader(path).stream():
        entity = chunk.entity_path
        paths.add(entity)
        if chunk.is_static:
            static.add(entity)
            continue
        batch = chunk.to_record_batch()
        if "Transform3D:translation" in batch.schema.names:
            poses[entity] += chunk.num_rows
        if "timeStamp" in batch.schema.names:
            ns = batch.column(batch.schema.get_field_index("timeStamp")).cast(pa.int64()).to_numpy()
            lo, hi = int(ns.min()) // 1_000_000, int(ns.max()) // 1_000_000
            old = ranges.get(entity, (lo, hi))
            ranges[entity] = (min(old[0], lo), max(old[1], hi))
    return paths, dict(poses), ranges, static


def check_against_scene(path: Path, scene: Scene, *, headset: bool, image: bool) -> None:
    paths, poses, ranges, static = read_rrd(path)
    assert {"/world/box", "/world/table", "/log", "/world/events/pick", "/world/events/place"} <= paths
    assert {"/order/person", "/order/model"} <= static
    assert {f"/world/initial/{i}" for i in range(len(scene.initial))} <= static
    for p in scene.placements:
        entity = f"/world/objects/{p.step}"
        assert poses[entity] == len(p.trajectory), entity
        assert ranges[entity] == (p.trajectory.start_ms, p.trajectory.end_ms)
    assert ranges["/log"] == (scene.start_ms, scene.end_ms)
    assert ("/world/headset" in poses) == headset
    if headset:
        h = scene.headset_trajectory
        assert poses["/world/headset"] == len(h) and ranges["/world/headset"] == (h.start_ms, h.end_ms)
    assert ("/image/top_down" in paths) == image


def test_saved_recording_matches_the_scene(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = write_dataset(tmp_path / "boxed", participants=1, scenes_per_participant=1)
    write_scene(root, 3, 1, order=("003 cracker box", "017 orange", "017 orange"), with_headset=True, with_image=True)
    out = tmp_path / "scene.rrd"
    code, stdout, err = run(capsys, "view", str(root), "p3_s1", "--save", str(out), "--json")
    assert code == 0, err
    result = json.loads(stdout)
    assert result["problems"] == [] and result["headset_poses"] > 0
    scene = Dataset.open(root)["p3_s1"]
    check_against_scene(out, scene, headset=True, image=True)
    assert result["objects"] == {f"world/objects/{p.step}": len(p.trajectory) for p in scene}


def test_missing_headset_and_image_are_one_line_each(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = write_dataset(tmp_path / "boxed", participants=1, scenes_per_participant=1)
    out = tmp_path / "s.rrd"
    code, _, err = run(capsys, "view", str(root), "p1_s1", "--save", str(out), "--no-plan")
    assert code == 0
    notes = err.strip().splitlines()
    assert len(notes) == 2 and "no headset file" in notes[0] and "no top-down image" in notes[1]
    paths, *_ = read_rrd(out)
    assert "/world/headset" not in paths and "/order/model" not in paths and "/order/person" in paths


def test_a_truncated_trajectory_shows_the_rest(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = tmp_path / "boxed"
    write_scene(root, 1, 1, order=("003 cracker box", "013 apple", "012 strawberry"), broken="truncated_trajectory")
    out = tmp_path / "s.rrd"
    code, stdout, err = run(capsys, "view", str(root), "p1_s1", "--save", str(out), "--json", "--no-plan")
    assert code == 0, err
    problems = json.loads(stdout)["problems"]
    assert sum("trajectory not shown" in p for p in problems) == 1
    _, poses, _, _ = read_rrd(out)
    assert len([e for e in poses if e.startswith("/world/objects/")]) == 2


def test_unknown_scene_suggests_close_ones(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = write_dataset(tmp_path / "boxed", participants=2, scenes_per_participant=2)
    code, _, err = run(capsys, "view", str(root), "p1_s3", "--save", str(tmp_path / "x.rrd"))
    assert code == 1 and "no scene 'p1_s3'" in err and "'p1_s1'" in err and len(err.strip().splitlines()) == 1


def test_unwritable_output_and_missing_extra(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    root = write_dataset(tmp_path / "boxed", participants=1, scenes_per_participant=1)
    code, _, err = run(capsys, "view", str(root), "p1_s1", "--save", str(tmp_path / "nowhere" / "s.rrd"))
    assert code == 1 and "does not exist" in err and len(err.strip().splitlines()) == 1
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run(capsys, "view", str(root), "p1_s1", "--save", str(blocker / "s.rrd"))
    assert code == 1 and len(err.strip().splitlines()) == 1
    monkeypatch.setitem(sys.modules, "rerun", None)  # as if rerun-sdk were not installed
    code, _, err = run(capsys, "view", str(root), "p1_s1", "--save", str(tmp_path / "s.rrd"))
    assert code == 1 and "pip install 'packseq[view]'" in err and len(err.strip().splitlines()) == 1


@pytest.mark.realdata
def test_real_scene_with_headset_and_image(
    boxed_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ds = Dataset.open(boxed_root)
    scene = next(s for s in ds if s.has_headset and s.has_image)
    out = tmp_path / f"{scene.name}.rrd"
    code, stdout, err = run(
        capsys, "view", str(boxed_root), scene.name, "--save", str(out), "--method", "greedy", "--json", "--no-cache"
    )
    assert code == 0, err
    assert json.loads(stdout)["problems"] == []
    check_against_scene(out, scene, headset=True, image=True)
    # the box estimate puts every placed object's final position inside the box (within a few cm)
    from packseq.view import geometry

    origin = geometry.box_origin(scene.placements)
    half = geometry.box_half_sizes_world()
    inside = [np.all(np.abs((p.trajectory.translations[-1] - origin)[[0, 2]]) <= half[[0, 2]] + 0.05) for p in scene]
    assert np.mean(inside) > 0.9
