"""The BoxED loader on synthetic scenes written by tests/factories.py."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import packseq.data.trajectory as trajectory_module
from packseq.data import Dataset, Placement, Scene, layout
from packseq.errors import DataError
from tests.fixtures.factories import BROKEN_KINDS, OPEN_TIME_KINDS, write_dataset, write_scene


def events_of(folder: Path) -> list[dict]:
    return json.loads((folder / layout.PICKPLACE).read_text())


# --- object model -----------------------------------------------------------------------------------


def test_copies_of_one_object_have_their_own_unique_id_and_trajectory(tmp_path: Path) -> None:
    folder = write_scene(tmp_path, 1, 1, order=["orange", "apple", "orange"], seconds_per_object=2.0)
    scene = Dataset.open(tmp_path)[(1, 1)]
    assert scene.order == ("017 orange", "013 apple", "017 orange")
    oranges = [p for p in scene.placements if p.object == "017 orange"]
    assert len({p.unique_id for p in oranges}) == 2
    # each copy reads the file named by its own id, and the two differ
    assert oranges[0].trajectory.path != oranges[1].trajectory.path
    assert oranges[0].trajectory.start_ms != oranges[1].trajectory.start_ms
    ids = [e["id"] for e in events_of(folder)]
    assert [p.id for p in scene.placements] == ids


def test_replacement_keeps_the_final_placement_and_records_it(tmp_path: Path) -> None:
    # events: cracker box, apple, strawberry, cracker box again -> order apple, strawberry, cracker box
    folder = write_scene(tmp_path, 1, 1, order=["003", "013", "012"], replace=[0])
    scene = Dataset.open(tmp_path)[(1, 1)]
    raw = events_of(folder)
    assert scene.raw_order == ("003 cracker box", "013 apple", "012 strawberry", "003 cracker box")
    assert scene.order == ("013 apple", "012 strawberry", "003 cracker box")
    assert len(scene.events) == 4 and len(scene.placements) == 3
    (rep,) = scene.replacements
    assert rep.object == "003 cracker box" and rep.events == (0, 3) and rep.step == 2 and rep.count == 1
    box = scene.placements[2]
    assert box.replaced and box.event == 3
    # the kept pose is the final one, not the first
    assert np.allclose(box.place.translation, raw[3]["placeTranslation"])
    assert not np.allclose(box.place.translation, raw[0]["placeTranslation"])
    assert [p.replaced for p in scene.placements] == [False, False, True]


def test_immediate_replacement_and_double_replacement(tmp_path: Path) -> None:
    write_scene(tmp_path, 1, 1, order=["apple", "pear"], replace=[1, 1])
    scene = Dataset.open(tmp_path)[(1, 1)]
    assert scene.raw_order == ("013 apple", "016 pear", "016 pear", "016 pear")
    assert scene.order == ("013 apple", "016 pear")
    assert scene.replacements[0].count == 2


def test_left_on_table_is_initial_multiset_minus_packed(tmp_path: Path) -> None:
    write_scene(tmp_path, 1, 1, order=["banana", "orange"], left_on_table=["orange", "golf ball"])
    scene = Dataset.open(tmp_path)[(1, 1)]
    assert scene.left_on_table == ("017 orange", "058 golf ball")
    assert sorted(o.object for o in scene.initial) == ["011 banana", "017 orange", "017 orange", "058 golf ball"]
    assert scene.anomalies == ()


def test_packed_more_than_on_the_table_is_reported(tmp_path: Path) -> None:
    folder = write_scene(tmp_path, 1, 1, order=["banana", "orange"])
    initial = json.loads((folder / layout.INITIAL).read_text())
    (folder / layout.INITIAL).write_text(json.dumps([o for o in initial if o["name"].startswith("011")]))
    scene = Dataset.open(tmp_path)[(1, 1)]
    assert scene.left_on_table == ()
    assert [a.kind for a in scene.anomalies] == ["packed_not_on_table"]
    assert "017 orange" in scene.anomalies[0].message


def test_out_of_range_place_translation_is_reported_not_dropped(tmp_path: Path) -> None:
    folder = write_scene(tmp_path, 1, 1, order=["apple", "pear"])
    events = events_of(folder)
    events[1]["placeTranslation"] = [0.2, 1.3, -0.1]
    (folder / layout.PICKPLACE).write_text(json.dumps(events))
    scene = Dataset.open(tmp_path)[(1, 1)]
    assert scene.order == ("013 apple", "016 pear")
    assert [a.kind for a in scene.anomalies] == ["place_out_of_range"]
    assert np.allclose(scene.placements[1].place.translation, [0.2, 1.3, -0.1])


def test_out_of_range_message_shows_the_value_as_written(tmp_path: Path) -> None:
    folder = write_scene(tmp_path, 1, 1, order=["apple", "pear"])
    events = events_of(folder)
    events[1]["placeTranslation"] = [0.367, 1.0000003, 0.445]  # rounded to 3 places it would look inside
    (folder / layout.PICKPLACE).write_text(json.dumps(events))
    (anomaly,) = Dataset.open(tmp_path)[(1, 1)].anomalies
    assert "(0.367, 1.0000003, 0.445)" in anomaly.message
    assert anomaly.message.endswith("y in [0, 1]): y = 1.0000003")


def test_orphan_trajectory_and_stray_files_are_reported(tmp_path: Path) -> None:
    folder = write_scene(tmp_path, 1, 1, order=["apple"])
    (folder / "017 orange(Clone)-5_trajectory.json").write_text("[]")
    (folder / "notes.txt").write_text("hi")
    kinds = sorted(a.kind for a in Dataset.open(tmp_path)[(1, 1)].anomalies)
    assert kinds == ["orphan_trajectory", "unexpected_file"]


def test_container_protocol_and_reprs(tmp_path: Path) -> None:
    write_dataset(tmp_path, participants=2, scenes_per_participant=3)
    write_scene(tmp_path, 10, 2, order=["apple"])
    ds = Dataset.open(tmp_path)
    assert len(ds) == 7
    keys = [s.key for s in ds]
    assert keys == sorted(keys) and keys[-1] == (10, 2)  # numeric order, not "p10" < "p2"
    assert ds[(10, 2)] is ds["p10_s2"]
    assert (10, 2) in ds and (10, 3) not in ds
    with pytest.raises(KeyError, match=r"\(10, 3\)"):
        ds[(10, 3)]
    assert [p.participant for p in ds.participants] == [1, 2, 10]
    assert len(ds.participant(1)) == 3 and ds.participant(1)[2].scene == 2
    scene = ds[(10, 2)]
    assert isinstance(scene, Scene) and scene.name == "p10_s2" and len(scene) == 1
    assert isinstance(scene[0], Placement) and list(scene) == list(scene.placements)
    assert "207" not in repr(ds) and "7 scenes" in repr(ds)
    assert repr(scene) == "Scene(p10_s2, 1 objects)"
    assert "013 apple" in repr(scene[0])
    assert ds.orders() == [s.order for s in ds]


def test_objects_are_immutable(tmp_path: Path) -> None:
    write_scene(tmp_path, 1, 1, order=["apple"])
    scene = Dataset.open(tmp_path)[(1, 1)]
    with pytest.raises(AttributeError):
        scene.participant = 2  # type: ignore[misc]
    with pytest.raises(ValueError):
        scene.placements[0].place.translation[0] = 5.0
    with pytest.raises(ValueError):
        scene.placements[0].trajectory.translations[0, 0] = 5.0


# --- laziness ---------------------------------------------------------------------------------------


def test_opening_and_reading_orders_parses_no_trajectory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write_dataset(tmp_path)
    write_scene(tmp_path, 9, 1, order=["apple"], with_headset=True, with_image=True)
    calls: list[object] = []
    real_single, real_many = trajectory_module.read_trajectory, trajectory_module.read_trajectories
    monkeypatch.setattr(trajectory_module, "read_trajectory", lambda *a, **k: calls.append(a) or real_single(*a, **k))
    monkeypatch.setattr(trajectory_module, "read_trajectories", lambda *a, **k: calls.append(a) or real_many(*a, **k))
    original_open = Path.open

    def spy_read_bytes(self: Path) -> bytes:
        if self.name.endswith(layout.TRAJECTORY_SUFFIX):
            calls.append(self)
        with original_open(self, "rb") as fh:
            return fh.read()

    monkeypatch.setattr(Path, "read_bytes", spy_read_bytes)
    ds = Dataset.open(tmp_path)
    orders = ds.orders()
    _ = [(s.left_on_table, s.replacements, s.initial, s.has_headset, s.has_image) for s in ds]
    assert len(orders) == len(ds) and calls == []
    assert not any(p.trajectory_loaded for s in ds for p in s.placements)
    placement = ds[(9, 1)].placements[0]
    placement.trajectory  # noqa: B018
    assert [c for c in calls if isinstance(c, Path)] == [placement.trajectory_path]  # that file, only


def test_trajectory_is_read_once_and_cached(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    write_scene(tmp_path, 1, 1, order=["apple", "pear"])
    reads: list[Path] = []
    real = trajectory_module.read_trajectory
    monkeypatch.setattr(trajectory_module, "read_trajectory", lambda p: reads.append(p) or real(p))
    placement = Dataset.open(tmp_path)[(1, 1)].placements[0]
    first = placement.trajectory
    assert placement.trajectory is first and reads == [placement.trajectory_path]


def test_load_trajectories_fills_every_cache_and_reports_progress(tmp_path: Path) -> None:
    write_dataset(tmp_path, participants=5, scenes_per_participant=4)
    ds = Dataset.open(tmp_path)
    seen: list[int] = []
    assert ds.load_trajectories(progress=seen.append, workers=2) is ds
    assert sum(seen) == sum(len(s) for s in ds)
    assert all(s.trajectories_loaded for s in ds)
    assert ds.load_trajectories(progress=seen.append) is ds  # nothing left to read


def test_headset_and_image_are_lazy_and_none_when_absent(tmp_path: Path) -> None:
    write_scene(tmp_path, 1, 1, order=["apple", "pear"], with_headset=True, with_image=True)
    write_scene(tmp_path, 1, 2, order=["apple"])
    ds = Dataset.open(tmp_path)
    with_files, without = ds[(1, 1)], ds[(1, 2)]
    assert with_files.has_headset and with_files.has_image
    headset = with_files.headset_trajectory
    assert headset is not None and headset.rotations.shape == (len(headset), 3, 3)
    assert headset.start_ms == 0 and with_files.headset_trajectory is headset
    assert with_files.image is not None and with_files.image.size == (8, 6)
    assert without.headset_trajectory is None and without.image is None


# --- durations and the frame -------------------------------------------------------------------------


def test_duration_spans_first_to_last_sample_of_any_object(tmp_path: Path) -> None:
    write_scene(tmp_path, 1, 1, order=["apple", "pear", "plum"], t0_ms=2500, seconds_per_object=3.0)
    write_scene(tmp_path, 1, 2, order=["apple", "pear"], replace=[0], seconds_per_object=2.0)
    ds = Dataset.open(tmp_path)
    scene = ds[(1, 1)]
    assert scene.start_ms == 2500 and scene.duration_s == pytest.approx(9.0)
    assert ds[(1, 2)].duration_s == pytest.approx(6.0)  # three events of 2 s


def test_to_frame_has_one_row_per_cleaned_placement(tmp_path: Path) -> None:
    write_scene(tmp_path, 2, 1, order=["apple", "orange", "orange"], replace=[0])
    write_scene(tmp_path, 1, 3, order=["bread"])
    ds = Dataset.open(tmp_path)
    frame = ds.to_frame()
    required = ["participant", "scene", "step", "object", "unique_id", "replaced", "place_x", "place_y", "place_z"]
    assert list(frame.columns[: len(required)]) == required
    assert {"traj_start_ms", "traj_end_ms", "traj_samples"} <= set(frame.columns)
    assert len(frame) == 4
    assert frame[["participant", "scene"]].drop_duplicates().values.tolist() == [[1, 3], [2, 1]]
    p2 = frame[frame.participant == 2]
    assert p2.object.tolist() == ["017 orange", "017 orange", "013 apple"]
    assert p2.step.tolist() == [0, 1, 2] and p2.replaced.tolist() == [False, False, True]
    for row, placement in zip(p2.itertuples(), ds[(2, 1)].placements, strict=True):
        assert row.unique_id == placement.unique_id
        assert row.place_y == placement.place.translation[1]
        assert row.traj_samples == len(placement.trajectory)
        assert row.traj_end_ms == placement.trajectory.end_ms


# --- validation ---------------------------------------------------------------------------------------

EXPECTED = {
    "truncated_json": (layout.PICKPLACE, None, "truncated JSON"),
    "missing_file": (layout.PICKPLACE, None, "missing file"),
    "missing_initial": (layout.INITIAL, None, "missing file"),
    "missing_trajectory": (layout.TRAJECTORY_SUFFIX, None, "missing trajectory file"),
    "truncated_trajectory": (layout.TRAJECTORY_SUFFIX, None, "truncated JSON"),
    "wrong_type": (layout.PICKPLACE, "[0].placeTranslation", "string"),
    "wrong_shape": (layout.PICKPLACE, "[0].pickTranslation", "3 numbers"),
    "bad_rotation": (layout.PICKPLACE, "[0].placeRotation", "3x3"),
    "bad_trajectory_rotation": (layout.TRAJECTORY_SUFFIX, ".rotation", "3x3"),
    "bad_id": (layout.PICKPLACE, "[0].id", "does not look like"),
    "unknown_object": (layout.PICKPLACE, "[0].id", "unknown object"),
    "not_a_list": (layout.PICKPLACE, None, "expected a list"),
    "missing_key": (layout.PICKPLACE, "[0].placeRotation", "missing key"),
}


def test_every_broken_kind_has_an_expectation() -> None:
    assert set(EXPECTED) == set(BROKEN_KINDS)


@pytest.mark.parametrize("kind", BROKEN_KINDS)
def test_broken_scene_is_an_error_naming_file_and_field(tmp_path: Path, kind: str) -> None:
    write_scene(tmp_path, 1, 1, order=["apple", "pear"])
    write_scene(tmp_path, 1, 2, order=["apple", "pear"], broken=kind)
    suffix, field, words = EXPECTED[kind]
    with pytest.raises(DataError) as info:
        Dataset.open(tmp_path).load_trajectories()
    error = info.value
    assert error.path is not None and error.path.name.endswith(suffix) and error.path.parent.name == "p1_s2"
    assert words in str(error) and str(error.path) in str(error)
    if field is not None:
        assert error.field is not None and error.field.endswith(field)


@pytest.mark.parametrize("kind", BROKEN_KINDS)
def test_skip_invalid_loads_the_rest_and_reports_the_reason(tmp_path: Path, kind: str) -> None:
    write_scene(tmp_path, 1, 1, order=["apple", "pear"])
    write_scene(tmp_path, 1, 2, order=["apple", "pear"], broken=kind)
    ds = Dataset.open(tmp_path, skip_invalid=True)
    if kind in OPEN_TIME_KINDS:
        assert [s.key for s in ds] == [(1, 1)]
    else:  # only visible once trajectories are read
        assert len(ds) == 2
        ds = ds.load_trajectories(skip_invalid=True)
        assert [s.key for s in ds] == [(1, 1)]
    (skipped,) = ds.skipped
    assert skipped.scene == "p1_s2" and EXPECTED[kind][2] in skipped.reason


def test_every_entry_of_the_root_is_loaded_or_reported(tmp_path: Path) -> None:
    write_scene(tmp_path, 1, 1, order=["apple"])
    (tmp_path / "p1_s2_backup").mkdir()
    (tmp_path / "README.md").write_text("hello")
    (tmp_path / "p3_s1").write_text("a file named like a scene")
    write_scene(tmp_path / "tmp", 0, 0)  # tmp/p0_s0 is one level too deep
    (tmp_path / "p01_s1").mkdir()  # same numbers as p1_s1
    ds = Dataset.open(tmp_path)
    assert [s.name for s in ds] == ["p1_s1"]
    reported = {s.scene: s.reason for s in ds.skipped}
    assert set(reported) == {"p1_s2_backup", "README.md", "p3_s1", "tmp", "p01_s1"}
    assert "p<P>_s<S>" in reported["p1_s2_backup"] and "file" in reported["p3_s1"]


def test_duplicate_scene_numbers_are_reported(tmp_path: Path) -> None:
    write_scene(tmp_path, 1, 1, order=["apple"])
    (tmp_path / "p01_s1").mkdir()
    ds = Dataset.open(tmp_path)
    assert [s.name for s in ds] == ["p1_s1"]
    assert [s.scene for s in ds.skipped] == ["p01_s1"] and "same participant and scene" in ds.skipped[0].reason


def test_open_rejects_a_missing_or_empty_root(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="nope: does not exist"):
        Dataset.open(tmp_path / "nope")
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(DataError, match=r"file\.txt: not a folder"):
        Dataset.open(tmp_path / "file.txt")
    (tmp_path / "file.txt").unlink()
    with pytest.raises(DataError, match="no scene folders"):
        Dataset.open(tmp_path)


def test_a_scene_with_no_events_loads_with_an_empty_order(tmp_path: Path) -> None:
    write_scene(tmp_path, 1, 1, order=[], left_on_table=["apple"])
    scene = Dataset.open(tmp_path).load_trajectories()[(1, 1)]
    assert scene.order == () and scene.left_on_table == ("013 apple",) and scene.duration_s == 0.0


def test_booleans_are_not_numbers(tmp_path: Path) -> None:
    folder = write_scene(tmp_path, 1, 1, order=["apple"])
    events = events_of(folder)
    events[0]["pickTranslation"] = [True, 0.0, 0.1]
    (folder / layout.PICKPLACE).write_text(json.dumps(events))
    with pytest.raises(DataError, match=r"pickTranslation.*3 numbers"):
        Dataset.open(tmp_path)


def test_the_folder_above_the_scenes_is_refused_with_a_pointer(tmp_path: Path) -> None:
    write_dataset(tmp_path / "Dataset", participants=1, scenes_per_participant=2)
    (tmp_path / "README.md").write_text("BoxED")
    with pytest.raises(DataError, match=r"no scene folders in it .* subfolder Dataset/ holds 2 scene folders"):
        Dataset.open(tmp_path)
    with pytest.raises(DataError, match="no scene folders"):
        Dataset.open(tmp_path, skip_invalid=True)


def test_a_symlink_loop_among_the_scenes_is_reported(tmp_path: Path) -> None:
    write_dataset(tmp_path, participants=1, scenes_per_participant=1)
    (tmp_path / "p9_s1").symlink_to(tmp_path / "p9_s1")
    with pytest.raises(DataError, match=r"p9_s1: cannot open scene folder"):
        Dataset.open(tmp_path)
    ds = Dataset.open(tmp_path, skip_invalid=True)
    assert len(ds) == 1 and [s.scene for s in ds.skipped] == ["p9_s1"]
