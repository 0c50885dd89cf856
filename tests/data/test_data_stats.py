"""``dataset_stats`` on synthetic datasets whose true figures follow from how the factory writes them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import special

from packseq.data import Dataset
from packseq.data.stats import dataset_stats
from tests.fixtures.factories import write_dataset, write_scene

KEYS = {
    "scenes",
    "participants",
    "placements",
    "replacements",
    "left_on_table",
    "objects",
    "objects_per_scene",
    "duration_s",
    "gamma",
    "seconds_per_object",
    "per_object",
    "skipped",
}


def test_counts_and_exact_timing(tmp_path: Path) -> None:
    # every raw event takes 3 s in the factory, so duration = 3 s x events
    write_scene(tmp_path, 1, 1, order=["apple", "pear", "plum"], seconds_per_object=3.0)
    write_scene(tmp_path, 1, 2, order=["apple", "apple", "pear", "bread", "lemon"], seconds_per_object=3.0)
    write_scene(tmp_path, 2, 1, order=["apple", "mug"], left_on_table=["banana", "plum"], seconds_per_object=3.0)
    write_scene(tmp_path, 3, 1, order=["mug", "bread", "pear", "plum"], replace=[1], seconds_per_object=3.0)
    result = dataset_stats(Dataset.open(tmp_path))
    assert set(result) == KEYS
    assert result["scenes"] == 4 and result["participants"] == 3
    assert result["placements"] == 3 + 5 + 2 + 4 and result["replacements"] == 1 and result["left_on_table"] == 2
    assert result["objects"] == 6  # apple, pear, plum, bread, lemon, mug; the banana was never packed
    assert result["per_object"]["013 apple"] == 4 and "011 banana" not in result["per_object"]
    assert list(result["per_object"]) == sorted(result["per_object"])  # catalogue (YCB number) order
    assert result["objects_per_scene"] == {"mean": 3.5, "min": 2, "max": 5}
    durations = np.array([9.0, 15.0, 6.0, 15.0])  # the re-placement adds one event to p3_s1
    assert result["duration_s"]["mean"] == pytest.approx(durations.mean(), abs=1e-4)
    assert result["duration_s"]["sd"] == pytest.approx(durations.std(ddof=1), abs=1e-4)
    assert result["skipped"] == []


def test_seconds_per_object_is_the_least_squares_slope(tmp_path: Path) -> None:
    for s, n in enumerate([2, 3, 5, 8], start=1):
        write_scene(tmp_path, 1, s, order=["apple"] * n, seconds_per_object=4.0)
    assert dataset_stats(Dataset.open(tmp_path))["seconds_per_object"] == pytest.approx(4.0, abs=1e-4)


def test_gamma_fit_satisfies_the_maximum_likelihood_equations(tmp_path: Path) -> None:
    write_dataset(tmp_path, participants=4, scenes_per_participant=4, seed=2)
    ds = Dataset.open(tmp_path)
    result = dataset_stats(ds)
    d = np.array([s.duration_s for s in ds])
    k, theta = result["gamma"]["shape"], result["gamma"]["scale"]
    # with the location fixed at 0 the MLE has k*theta = mean and log k - digamma(k) = log mean - mean log
    assert k * theta == pytest.approx(d.mean(), rel=1e-3)
    assert np.log(k) - special.digamma(k) == pytest.approx(np.log(d.mean()) - np.log(d).mean(), rel=1e-2)


def test_skipped_scenes_are_listed_and_left_out(tmp_path: Path) -> None:
    write_scene(tmp_path, 1, 1, order=["apple", "pear"])
    write_scene(tmp_path, 1, 2, order=["apple"], broken="truncated_trajectory")
    write_scene(tmp_path, 1, 3, order=["apple"], broken="bad_rotation")
    ds = Dataset.open(tmp_path, skip_invalid=True).load_trajectories(skip_invalid=True)
    result = dataset_stats(ds)
    assert result["scenes"] == 1 and result["placements"] == 2
    assert [s["scene"] for s in result["skipped"]] == ["p1_s3", "p1_s2"]
    assert all(s["reason"] for s in result["skipped"])


def test_too_little_data_gives_none_not_an_error(tmp_path: Path) -> None:
    write_scene(tmp_path, 1, 1, order=["apple", "pear"])
    result = dataset_stats(Dataset.open(tmp_path))
    assert result["gamma"] is None and result["seconds_per_object"] is None and result["duration_s"]["sd"] is None
