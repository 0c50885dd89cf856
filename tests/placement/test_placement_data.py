"""The box frame, resting faces and height maps on synthetic poses (packseq.data.boxframe/faces/heightmap)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.lib.stride_tricks import sliding_window_view

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.data.boxframe import (
    BOX_HEIGHT_M,
    BOX_LENGTH_M,
    BOX_ORIGIN_WORLD,
    BOX_ROTATION_WORLD,
    BOX_WIDTH_M,
    fit_box_pose,
    out_of_frame_kind,
    rotation_in_box,
    to_box_metres,
    to_normalised,
    world_to_box,
)
from packseq.data.faces import face_rotation, footprint, geometry, raw_face, yaw_difference, yaw_of
from packseq.data.heightmap import NX, NZ, BoxState, obb_penetration, place, scene_steps
from packseq.placement.candidates import window, window_mean
from tests.fixtures.factories import write_dataset, write_scene


def test_normalised_translation_maps_to_metres_and_back() -> None:
    t = np.array([1.0, 1.0, -1.0])
    m = to_box_metres(t)
    assert m == pytest.approx([BOX_WIDTH_M / 2, BOX_HEIGHT_M, -BOX_LENGTH_M / 2])
    assert to_normalised(m) == pytest.approx(t)


@pytest.mark.parametrize(
    ("t", "kind"),
    [
        ([0.0, 0.5, 0.0], None),
        ([0.2, 1.3, 0.1], "above_rim"),
        ([0.2, -0.05, 0.1], "below_floor"),
        ([1.05, 0.2, 0.0], "on_rim"),
        ([0.0, 0.2, -1.5], "outside"),
    ],
)
def test_out_of_frame_kinds(t: list[float], kind: str | None) -> None:
    assert out_of_frame_kind(t) == kind


def test_box_pose_fit_recovers_a_known_pose() -> None:
    rng = np.random.default_rng(1)
    t = rng.uniform([-1, 0, -1], [1, 1, 1], size=(200, 3))
    world = BOX_ORIGIN_WORLD + to_box_metres(t) @ BOX_ROTATION_WORLD.T + rng.normal(0, 0.002, size=(200, 3))
    fit = fit_box_pose(zip(t, world, strict=True))
    assert fit.origin_world == pytest.approx(BOX_ORIGIN_WORLD, abs=0.002)
    assert fit.scale == pytest.approx([BOX_WIDTH_M / 2, BOX_HEIGHT_M, BOX_LENGTH_M / 2], rel=0.02)
    assert fit.axes_world == pytest.approx(BOX_ROTATION_WORLD.T, abs=0.02)
    assert world_to_box(world[0]) == pytest.approx(to_box_metres(t[0]), abs=0.01)


def test_faces_of_a_box_are_named_by_which_size_points_up() -> None:
    g = geometry("003 cracker box", upright="+z")
    assert g.extents_m[2] == max(g.extents_m)  # the height goes to the upright axis
    assert g.raw_face_name("+z") == "upright" and g.raw_face_name("-z") == "upside down"
    thin, wide = sorted((0, 1), key=lambda a: g.extents_m[a])
    assert g.raw_face_name("+" + "xyz"[thin]) == "on its side"
    assert g.raw_face_name("-" + "xyz"[wide]) == "on its edge"
    can = geometry("005 tomato soup can", upright="+z")
    assert set(can.faces) == {"upright", "upside down", "on its side"}  # a can has no edge


@pytest.mark.parametrize("raw", ["+x", "-x", "+y", "-y", "+z", "-z"])
@pytest.mark.parametrize("yaw", [0.0, 0.4, math.pi / 2, 2.5])
def test_face_rotation_rests_on_its_face_at_its_yaw(raw: str, yaw: float) -> None:
    r = face_rotation(raw, yaw)
    assert np.allclose(r @ r.T, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
    assert raw_face(r) == raw
    assert yaw_difference(yaw_of(r), yaw % math.pi) == pytest.approx(0.0, abs=1e-9)


def test_footprint_turns_with_yaw() -> None:
    g = geometry("004 sugar box", upright="+z")
    fx0, fz0, h = footprint(g, "+z", 0.0)
    fx1, fz1, _ = footprint(g, "+z", math.pi / 2)
    assert (fx0, fz0) == pytest.approx((fz1, fx1)) and h == pytest.approx(g.extents_m[2])


def test_rotation_in_box_undoes_the_box_turn() -> None:
    assert raw_face(rotation_in_box(BOX_ROTATION_WORLD @ face_rotation("-x", 0.3))) == "-x"


def test_height_map_rises_under_a_placed_box_only() -> None:
    g = geometry("003 cracker box", upright="+y")
    state = BoxState()
    obj = place(g, [0.0, 0.0, 0.0], np.eye(3))
    state.add(obj)
    top = g.extents_m[1] / 2  # origin at the centre: half of it is under the floor
    assert state.heights.max() == pytest.approx(top)
    assert state.heights[0, 0] == 0.0 and state.heights[NX // 2, NZ // 2] == pytest.approx(top)
    covered = (state.heights > 0).mean()
    expected = g.extents_m[0] * g.extents_m[2] / (BOX_WIDTH_M * BOX_LENGTH_M)
    assert expected < covered < expected * 1.6  # footprints are grown by half a cell, never shrunk


def test_penetration_is_the_overlap_depth() -> None:
    g = geometry("013 apple", upright="+y")
    a = place(g, [0.0, 0.05, 0.0], np.eye(3))
    size = g.extents_m[0]
    assert obb_penetration(a, place(g, [size - 0.01, 0.05, 0.0], np.eye(3))) == pytest.approx(0.01)
    assert obb_penetration(a, place(g, [size + 0.01, 0.05, 0.0], np.eye(3))) == 0.0


def test_window_max_and_mean_match_brute_force() -> None:
    rng = np.random.default_rng(0)
    for _ in range(100):
        h = rng.random((NX, NZ))
        wx, wz = int(rng.integers(1, NX + 1)), int(rng.integers(1, NZ + 1))
        views = sliding_window_view(h, (wx, wz))
        assert np.array_equal(window(h, wx, wz), views.max(axis=(2, 3)))
        assert np.allclose(window_mean(h, wx, wz), views.mean(axis=(2, 3)))


def _stacked_scene(tmp_path: Path, participant: int = 1) -> Dataset:
    up = BOX_ROTATION_WORLD @ face_rotation("+y", 0.0)
    h = geometry("004 sugar box", upright="+y").extents_m[1]
    write_scene(
        tmp_path,
        participant,
        1,
        order=["004 sugar box", "004 sugar box", "013 apple"],
        places=[([0.0, 0.0, 0.0], up), ([0.0, h / BOX_HEIGHT_M, 0.0], up), ([0.8, 0.0, 0.8], up)],
    )
    return Dataset.open(tmp_path)


def test_scene_steps_give_the_box_before_each_placement(tmp_path: Path) -> None:
    ds = _stacked_scene(tmp_path)
    g = {k: geometry(k, upright="+y", base_origin=True) for k in ("004 sugar box", "013 apple")}
    steps = list(scene_steps(ds.scenes[0], g))
    assert [len(s.state.placed) for s in steps] == [0, 1, 2]
    assert steps[0].state.heights.max() == 0.0
    first = place(g["004 sugar box"], steps[0].position, steps[0].rotation)
    second = place(g["004 sugar box"], steps[1].position, steps[1].rotation)
    assert steps[1].state.surface_under(second) == pytest.approx(first.top)  # stacked on the first


def test_data_placements_cli_reports_faces_stacking_and_out_of_frame(tmp_path: Path, capsys) -> None:
    write_dataset(tmp_path / "a", participants=2, scenes_per_participant=1, seed=3)
    _stacked_scene(tmp_path / "a", participant=9)
    assert main(["data", "placements", str(tmp_path / "a"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ds = Dataset.open(tmp_path / "a")
    assert out["events"] == sum(len(s.events) for s in ds)
    assert out["placements"] == sum(len(s) for s in ds)
    expected = sum(out_of_frame_kind(e.place.translation) is not None for s in ds for e in s.events)
    assert out["out_of_frame"]["events"] == expected
    sugar = out["objects"]["004 sugar box"]
    assert sugar["faces"]["upright"] > 0 and 0 < sugar["on_object"] < 1  # one of the stacked pair is on the other
    assert sum(sugar["zones"].values()) == pytest.approx(1.0)
    assert main(["data", "placements", str(tmp_path / "a")]) == 0
    assert "per object type" in capsys.readouterr().out


def test_vectorised_penetration_matches_the_pairwise_one() -> None:
    from scipy.spatial.transform import Rotation

    from packseq.data.heightmap import max_penetration

    rng = np.random.default_rng(2)
    g = geometry("003 cracker box", upright="+z")
    for _ in range(30):
        a = place(g, rng.uniform(-0.1, 0.1, 3), Rotation.random(random_state=rng).as_matrix())
        others = [
            place(g, rng.uniform(-0.15, 0.15, 3), Rotation.random(random_state=rng).as_matrix()) for _ in range(5)
        ]
        assert max_penetration(a, others) == pytest.approx(max(obb_penetration(a, b) for b in others), abs=1e-12)
    assert max_penetration(a, []) == 0.0


def test_window_maxima_share_one_pass_over_the_walled_map() -> None:
    """``candidates`` takes the surface and the ring round each window from one set of window maxima of the map
    inside walls as high as the box: the same numbers as two separate passes, for every window size."""
    from packseq.placement.candidates import _map, _widen, window, window_mean

    rng = np.random.default_rng(1)
    for wx in range(1, NX + 1):
        for wz in (1, 2, 3, int(rng.integers(4, NZ + 1))):
            heights = rng.random((NX, NZ)) * 0.2
            heights[rng.random((NX, NZ)) < 0.3] = 0.0
            sat, padded = _map(heights)
            inner = window(padded, wx, wz)
            assert np.array_equal(inner[1 : NX - wx + 2, 1 : NZ - wz + 2], window(heights, wx, wz))
            assert np.array_equal(_widen(_widen(inner, wx).T, wz).T, window(padded, wx + 2, wz + 2)), (wx, wz)
            mean = (sat[wx:, wz:] - sat[:-wx, wz:] - sat[wx:, :-wz] + sat[:-wx, :-wz]) / (wx * wz)
            assert np.array_equal(mean, window_mean(heights, wx, wz))
