"""Placements on the real BoxED data: the box pose, what `data placements` counts, the fitted mesh origins, and
the learned model against the baselines on held-out people."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from packseq.data import Dataset
from packseq.data.boxframe import BOX_ORIGIN_WORLD, BOX_ROTATION_WORLD, HALF, fit_box_pose, to_box_metres
from packseq.data.faces import fit_geometries, geometry
from packseq.data.heightmap import dataset_steps, place
from packseq.placement import CentreBaseline, LearnedPlacement, LowestSpotBaseline
from packseq.placement.evaluation import evaluate_placements, feasible

pytestmark = pytest.mark.realdata


@pytest.fixture(scope="module")
def ds(boxed_root: Path) -> Dataset:
    return Dataset.open(boxed_root)


@pytest.fixture(scope="module")
def some(ds: Dataset) -> list:
    """Every fifth scene: enough people for two folds, quick to fit."""
    return [s for i, s in enumerate(ds) if i % 5 == 0]


def test_box_pose_from_trajectory_end_points(ds: Dataset) -> None:
    scenes = list(ds.filter(lambda s: s.participant % 4 == 0).load_trajectories())
    fit = fit_box_pose((p.place.translation, p.trajectory.translations[-1]) for s in scenes for p in s.placements)
    assert fit.origin_world == pytest.approx(BOX_ORIGIN_WORLD, abs=0.01)
    assert fit.axes_world == pytest.approx(BOX_ROTATION_WORLD.T, abs=0.03)
    assert fit.scale == pytest.approx(HALF, rel=0.05)
    assert fit.median_residual_m < 0.02


def test_out_of_frame_count_matches_the_raw_files(ds: Dataset, boxed_root: Path, capsys) -> None:
    from packseq.cli.main import main

    raw = 0
    for scene in ds:
        for event in json.loads((scene.path / "PickPlace_dataset.json").read_text()):
            x, y, z = event["placeTranslation"]
            raw += not (-1 <= x <= 1 and 0 <= y <= 1 and -1 <= z <= 1)
    assert main(["data", "placements", str(boxed_root), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["out_of_frame"]["events"] == raw
    assert sum(v["events"] for v in out["out_of_frame"]["by_kind"].values()) == raw
    assert out["events"] == sum(len(s.events) for s in ds)
    for key, o in out["objects"].items():
        assert sum(o["faces"].values()) == pytest.approx(1.0, abs=1e-3), key
        assert 0 <= o["on_object"] <= 1


def test_fitted_origins_bring_out_of_frame_objects_into_the_box(ds: Dataset) -> None:
    scenes = list(ds)
    fitted = fit_geometries(scenes)
    plain = {
        k: geometry(k, upright=("+" if g.upright_sign > 0 else "-") + "xyz"[g.upright_axis]) for k, g in fitted.items()
    }

    def outside(geoms: dict) -> float:
        centres = np.array(
            [
                place(geoms[p.object], to_box_metres(p.place.translation), _rot(p)).centre
                for s in scenes
                for p in s.placements
            ]
        )
        return float(np.mean((np.abs(centres[:, 0]) > HALF[0]) | (np.abs(centres[:, 2]) > HALF[2])))

    assert outside(fitted) < 0.5 * outside(plain)


def _rot(p: object) -> np.ndarray:
    from packseq.data.boxframe import rotation_in_box

    return rotation_in_box(p.place.rotation)  # type: ignore[attr-defined]


def test_learned_suggestions_flagged_feasible_pass_the_exact_check(some: list) -> None:
    train = [s for s in some if s.participant % 2 == 0]
    test = [s for s in some if s.participant % 2 == 1][:6]
    geoms = fit_geometries(train)
    model = LearnedPlacement(max_steps=300).fit(train, geometries=geoms)
    steps = dataset_steps(test, {**{k: geometry(k) for k in {p.object for s in test for p in s}}, **geoms})
    flagged = 0
    for step in steps:
        s = model.suggest(step.object, step.state)
        obj = place(model.geometry_of(step.object), s.position, s.rotation)
        if s.feasible:
            flagged += 1
            assert feasible(obj, step.state.placed), (step.scene, step.step, step.object)
    assert flagged >= 0.9 * len(steps)


def test_learned_beats_the_box_centre_on_held_out_people(some: list) -> None:
    def factory(train: list, geoms: dict) -> dict:
        return {
            "centre": CentreBaseline().fit(train, geometries=geoms),
            "lowest-spot": LowestSpotBaseline().fit(train, geometries=geoms),
            "learned": LearnedPlacement(max_steps=300).fit(train, geometries=geoms),
        }

    result = evaluate_placements(some, folds=2, resamples=200, factory=factory)
    m = result["methods"]
    assert m["learned"]["error_cm_median"]["value"] < m["centre"]["error_cm_median"]["value"]
    assert m["learned"]["feasible"]["value"] > m["centre"]["feasible"]["value"]
    assert result["sessions"] == len({s.participant for s in some})
