"""The loader on the real BoxED folder, checked against a deliberately simple independent reading.

The independent reading below uses only ``json`` and ``os`` and the rules as the issue states them, so a
bug in the loader's cleaning, matching or counting cannot hide behind the same bug in the test.
"""

from __future__ import annotations

import json
import os
import re
from collections import Counter
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from packseq.cli.main import main
from packseq.data import Dataset
from packseq.data.trajectory import read_trajectory_strict

pytestmark = pytest.mark.realdata


@pytest.fixture(scope="module")
def ds(boxed_root: Path) -> Dataset:
    return Dataset.open(boxed_root)


@cache
def simple(root: str, folder: str) -> dict:
    """An independent reading of one scene folder."""
    path = os.path.join(root, folder)
    with open(os.path.join(path, "PickPlace_dataset.json")) as fh:
        events = json.load(fh)
    with open(os.path.join(path, "initial_objects.json")) as fh:
        initial = json.load(fh)
    ids = [e["id"] for e in events]
    last = {i: k for k, i in enumerate(ids)}
    order_ids = sorted(last, key=last.get)
    name = lambda ident: ident.split("(Clone)")[0]  # noqa: E731
    left = Counter(re.sub(r"-\d+$", "", o["name"]) for o in initial)
    left.subtract(Counter(name(i) for i in set(ids)))
    return {
        "ids": ids,
        "order_ids": order_ids,
        "order": tuple(name(i) for i in order_ids),
        "left": sorted(Counter({k: v for k, v in left.items() if v > 0}).elements()),
        "files": set(os.listdir(path)),
        "events": events,
    }


def test_every_folder_is_loaded_or_reported(ds: Dataset, boxed_root: Path) -> None:
    entries = sorted(os.listdir(boxed_root))
    loaded = {s.path.name for s in ds}
    reported = {s.scene for s in ds.skipped}
    assert loaded | reported == set(entries) and not loaded & reported
    assert len(ds) == len([e for e in entries if re.fullmatch(r"p\d+_s\d+", e)])


def test_orders_match_an_independent_reading(ds: Dataset, boxed_root: Path) -> None:
    for scene in ds:
        ref = simple(str(boxed_root), scene.path.name)
        assert scene.order == ref["order"], scene.name
        assert len(scene.order) == len(set(ref["ids"]))
        assert [p.id for p in scene.placements] == ref["order_ids"]
        assert len(scene.events) == len(ref["ids"])
        assert list(scene.left_on_table) == ref["left"], scene.name


def test_replacements_match_duplicate_ids(ds: Dataset, boxed_root: Path) -> None:
    with_duplicates = 0
    for scene in ds:
        ids = simple(str(boxed_root), scene.path.name)["ids"]
        extra = len(ids) - len(set(ids))
        assert sum(r.count for r in scene.replacements) == extra
        assert sum(p.replaced for p in scene.placements) == sum(1 for n in Counter(ids).values() if n > 1)
        with_duplicates += extra > 0
    assert with_duplicates == sum(1 for s in ds if s.replacements) > 0


def test_each_placement_is_matched_to_its_own_trajectory_file(ds: Dataset, boxed_root: Path) -> None:
    for scene in ds:
        files = simple(str(boxed_root), scene.path.name)["files"]
        paths = [p.trajectory_path.name for p in scene.placements]
        assert len(set(paths)) == len(paths)
        assert all(f"{p.id}_trajectory.json" == name and name in files for p, name in zip(scene, paths, strict=True))


def test_optional_files_are_found_where_they_exist(ds: Dataset, boxed_root: Path) -> None:
    headsets = sum((boxed_root / s.path.name / "main_camera_trajectory.json").exists() for s in ds)
    images = sum((boxed_root / s.path.name / "top-down.png").exists() for s in ds)
    assert sum(s.has_headset for s in ds) == headsets and sum(s.has_image for s in ds) == images
    scene = next(s for s in ds if s.has_headset)
    headset = scene.headset_trajectory
    assert headset is not None and len(headset) > 0 and headset.rotations.shape[1:] == (3, 3)
    scene = next(s for s in ds if s.has_image)
    assert scene.image is not None and min(scene.image.size) > 0


def test_fast_reader_equals_strict_reader(ds: Dataset) -> None:
    ds.load_trajectories()
    sample = [p for i, s in enumerate(ds) if i % 4 == 0 for p in s.placements]
    for p in sample:
        strict = read_trajectory_strict(p.trajectory_path)
        assert np.array_equal(p.trajectory.timestamps_ms, strict.timestamps_ms)
        assert np.array_equal(p.trajectory.rotations, strict.rotations)
        assert np.array_equal(p.trajectory.translations, strict.translations)


def test_durations_match_raw_timestamps(ds: Dataset, boxed_root: Path) -> None:
    for scene in list(ds)[::25]:
        stamps = []
        for p in scene.placements:
            with open(boxed_root / scene.path.name / f"{p.id}_trajectory.json") as fh:
                stamps += [s["timeStamp"] for s in json.load(fh)]
        assert scene.duration_s == (max(stamps) - min(stamps)) / 1000


def test_out_of_range_place_translations_are_all_reported(ds: Dataset, boxed_root: Path) -> None:
    expected = 0
    for scene in ds:
        for e in simple(str(boxed_root), scene.path.name)["events"]:
            x, y, z = e["placeTranslation"]
            expected += not (-1 <= x <= 1 and 0 <= y <= 1 and -1 <= z <= 1)
    assert sum(a.kind == "place_out_of_range" for a in ds.anomalies) == expected


def test_frame_and_stats_agree_with_the_scenes(
    ds: Dataset, boxed_root: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    frame = ds.to_frame()
    assert len(frame) == sum(len(s) for s in ds)
    assert (frame.traj_end_ms >= frame.traj_start_ms).all() and (frame.traj_samples > 0).all()
    assert main(["data", "stats", str(boxed_root), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    distinct = sum(len(set(simple(str(boxed_root), s.path.name)["ids"])) for s in ds)
    events = sum(len(simple(str(boxed_root), s.path.name)["ids"]) for s in ds)
    assert result["scenes"] == len(ds) and result["placements"] == distinct == len(frame)
    assert result["replacements"] == events - distinct
    assert result["participants"] == len({s.path.name.split("_")[0] for s in ds})
    assert sum(result["per_object"].values()) == distinct
    assert result["gamma"]["shape"] * result["gamma"]["scale"] == pytest.approx(result["duration_s"]["mean"], rel=1e-3)
