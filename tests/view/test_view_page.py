"""The static scene section of the HTML report (no Rerun): timeline and top views of the box."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.view.page import box_steps_svg, footprint, scene_section, timeline_svg
from tests.fixtures.factories import write_dataset, write_scene


@pytest.fixture
def root(tmp_path: Path) -> Path:
    root = write_dataset(tmp_path / "boxed", participants=2, scenes_per_participant=2, seed=3)
    write_scene(root, 7, 1, order=("003 cracker box", "013 apple", "017 orange", "017 orange"), replace=[1])
    return root


def test_one_bar_per_object_and_one_box_view_per_placement(root: Path) -> None:
    scene = Dataset.open(root)["p7_s1"]
    n = len(scene)
    timeline = timeline_svg(scene)
    assert timeline.count("<rect") == n and "↺" in timeline  # the re-placed apple is marked
    for p in scene:
        assert f"{p.trajectory.start_ms / 1000:.2f}-{p.trajectory.end_ms / 1000:.2f} s" in timeline
    boxes = box_steps_svg(scene)
    # step k shows the k objects placed so far: 1 + 2 + ... + n footprints, each with its tooltip
    assert len(re.findall(r"<title>\d+\. ", boxes)) == n * (n + 1) // 2
    assert boxes.count('overflow="hidden"') == n


def test_footprint_is_centred_on_the_place_translation(root: Path) -> None:
    for p in Dataset.open(root)["p7_s1"]:
        x0, z0, x1, z1 = footprint(p)
        assert x0 < x1 and z0 < z1
        assert (x0 + x1) / 2 == pytest.approx(p.place.translation[0])
        assert (z0 + z1) / 2 == pytest.approx(p.place.translation[2])


def test_report_gets_the_scene_section(root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "report.html"
    code = main(["report", str(root), "-o", str(out), "--scene", "p7_s1", "--json"])
    stdout, err = capsys.readouterr()
    assert code == 0, err
    assert "scene" in json.loads(stdout)["figures"]
    html = out.read_text()
    assert '<section id="scene">' in html and "One demonstration: p7_s1" in html
    assert html.count('class="scene-timeline"') == 1 and html.count('class="scene-box"') == 1
    assert scene_section(Dataset.open(root).load_trajectories()["p7_s1"]) in html


def test_report_with_an_unknown_scene_is_one_line(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["report", str(root), "-o", str(tmp_path / "r.html"), "--scene", "p7_s2"])
    err = capsys.readouterr().err
    assert code == 1 and "no scene 'p7_s2'" in err and "'p7_s1'" in err and len(err.strip().splitlines()) == 1
