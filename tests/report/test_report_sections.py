"""``packseq report --placements --turing --sim N``: the optional sections, each from its own computation."""

from __future__ import annotations

import base64
import io
import json
import re
import sys
from pathlib import Path

import pytest

from packseq.cli.main import main
from packseq.report.sections import placements_section, sim_section
from tests.fixtures.factories import write_dataset
from tests.fixtures.plots import assert_png_not_blank


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """12 scenes of 4 participants: enough for 2 participant-grouped folds of the Turing judge."""
    return write_dataset(tmp_path_factory.mktemp("boxed"), participants=4, scenes_per_participant=3, seed=8)


@pytest.fixture(scope="module")
def full_report(dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict, str]:
    pytest.importorskip("mujoco")
    pytest.importorskip("sklearn")
    out = tmp_path_factory.mktemp("report") / "r.html"
    stdout = io.TextIOWrapper(io.BytesIO(), encoding="utf-8")
    argv = ["report", str(dataset), "-o", str(out), "--json", "--dpi", "30", "--folds", "2"]
    argv += ["--placements", "--turing", "--methods", "position,attributes-sample", "--sim", "1"]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sys, "stdout", stdout)
        code = main(argv)
        stdout.flush()
    return code, json.loads(stdout.buffer.getvalue()), out.read_text(encoding="utf-8")


def _section(page: str, anchor: str) -> str:
    match = re.search(rf'<section id="{anchor}">(.*?)</section>', page, flags=re.S)
    assert match is not None, f"no section {anchor}"
    return match.group(1)


def _images(html: str) -> list[bytes]:
    return [base64.b64decode(d) for d in re.findall(r'src="data:image/png;base64,([^"]+)"', html)]


def test_the_placements_section_shows_the_cv_table_and_the_error_figure(full_report: tuple[int, dict, str]) -> None:
    code, doc, page = full_report
    assert code == 0
    body = _section(page, "placements-evaluation")
    assert set(doc["placements"]) >= {"centre", "lowest-spot", "learned"}
    for name, figures in doc["placements"].items():
        assert f"<td>{name}</td>" in body
        assert f"{figures['error_cm_median']:.2f} [" in body and f"{100 * figures['feasible']:.1f}% [" in body
    (figure,) = _images(body)
    assert_png_not_blank(figure)
    assert "packseq evaluate" in body and "--placements --folds 2" in body and "plot placement-errors" in body
    assert '<a href="#placements-evaluation">' in page


def test_the_turing_section_shows_every_method_and_the_people(full_report: tuple[int, dict, str]) -> None:
    _, doc, page = full_report
    body = _section(page, "turing")
    assert list(doc["turing"]) == ["position", "attributes-sample"]
    rows = re.findall(r"<tr><td>([^<]*)</td>", body)
    assert rows == ["position", "attributes-sample", "people"]
    for auc in doc["turing"].values():
        assert 0 <= auc <= 1 and f"<td>{auc:.3f} [" in body
    (figure,) = _images(body)
    assert_png_not_blank(figure)
    assert "--turing --folds 2 --methods position,attributes-sample" in body


def test_the_sim_section_renders_a_replay_and_a_model_episode(full_report: tuple[int, dict, str]) -> None:
    _, doc, page = full_report
    body = _section(page, "simulation")
    episodes = doc["sim"]
    assert [e["poses"] for e in episodes][:1] == ["recorded"] and len(episodes) == 2
    assert episodes[0]["method"] == "human" and episodes[1]["method"] != "human"
    assert episodes[0]["scene"] == episodes[1]["scene"] and all(e["error"] is None for e in episodes)
    images = _images(body)
    assert len(images) == 4  # perspective and top view of each episode
    for image in images:
        assert_png_not_blank(image, min_colours=50)
    assert images[0] != images[1] and images[0] != images[2]
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", body)
    for e, caption in zip(episodes, captions, strict=True):
        assert f"{e['inside']}/{e['objects']} inside" in caption and e["scene"] in caption
    assert "demonstration replayed" in captions[0]


def test_turing_on_too_few_scenes_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("sklearn")
    small = write_dataset(tmp_path / "ds", participants=2, scenes_per_participant=2, seed=1)
    code = main(["report", str(small), "-o", str(tmp_path / "r.html"), "--turing", "--folds", "2"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and "--turing" in err, err
    assert not (tmp_path / "r.html").exists()


def test_a_sim_section_without_images_says_why() -> None:
    body = sim_section("cannot render: no OpenGL context (EGL)")
    assert "No rendered episodes: cannot render: no OpenGL context (EGL)" in body and "<img" not in body


def test_the_best_placement_cell_is_the_lowest_error_and_the_highest_share() -> None:
    def figure(value: float) -> dict:
        return {"value": value, "ci95": [value - 0.01, value + 0.01]}

    keys = ("error_cm_median", "error_cm", "error_xz_cm_median", "face", "yaw_deg", "feasible")
    result = {
        "folds": 2,
        "sessions": 4,
        "methods": {
            "a": {**{k: figure(5.0) for k in keys}, "face": figure(0.5), "feasible": figure(1.0)},
            "b": {**{k: figure(3.0) for k in keys}, "face": figure(0.9), "feasible": figure(0.8)},
        },
    }
    body = placements_section(result)  # no per_object: the figure is replaced by a line saying why
    rows = re.findall(r"<tr>(.*?)</tr>", body)[1:]
    marked = [re.findall(r"<td class=best>([^<]*)</td>", row) for row in rows]
    low = "3.00 [2.99, 3.01]"
    assert marked == [["100.0% [99.0%, 101.0%]"], [low, low, low, "90.0% [89.0%, 91.0%]", low]]
    assert "No per-object figure" in body


@pytest.mark.realdata
def test_shots_of_a_real_scene(boxed_root: Path) -> None:
    """One BoxED scene replayed and packed in the packaged model's order, both rendered (a few seconds)."""
    pytest.importorskip("mujoco")
    from packseq.cli.report_sections import sim_shots
    from packseq.data import Dataset

    ds = Dataset.open(boxed_root, skip_invalid=True)
    done, command = sim_shots(ds, 1, None, "p5_s1", show=False)
    assert not isinstance(done, str), done
    replay, planned = done
    scene = next(s for s in ds if s.name == "p5_s1")
    assert replay.poses == "recorded"
    assert [o.object for o in replay.result.objects] == [p.object for p in scene.placements]
    assert sorted(o.object for o in planned.result.objects) == sorted(p.object for p in scene.placements)
    assert planned.method == "attributes" and planned.poses in ("lowest-spot", "model")
    for shot in done:
        assert_png_not_blank(shot.perspective, min_colours=50)
        assert_png_not_blank(shot.top, min_colours=50)
    assert command.startswith("packseq sim run ") and "--method attributes" in command
