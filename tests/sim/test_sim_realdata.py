"""The simulator on the real demonstrations: the recorded poses land where the people put them when the box
is empty (the pose conversion is right), and whole episodes give consistent measures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from packseq.data import Dataset
from packseq.data.boxframe import BOX_LENGTH_M, BOX_WIDTH_M
from packseq.data.faces import fit_geometries
from packseq.data.heightmap import place
from packseq.sim.episode import PolicyPoses, RecordedPoses, make_simulator, run_episode

pytestmark = pytest.mark.realdata


@pytest.fixture(scope="module")
def data(boxed_root: Path) -> tuple[list, dict]:
    scenes = [s for s in Dataset.open(boxed_root, skip_invalid=True) if s.placements]
    return scenes, fit_geometries(scenes)


def test_first_placements_rest_where_the_person_put_them(data: tuple[list, dict]) -> None:
    scenes, geometries = data
    shifts, inside = [], []
    for scene in scenes[:: max(1, len(scenes) // 25)]:
        recorded = RecordedPoses(scene)
        key = recorded.objects[0]
        position, rotation = recorded.poses[0]
        box = place(geometries[key], position, rotation)
        if abs(box.centre[0]) > BOX_WIDTH_M / 2 or abs(box.centre[2]) > BOX_LENGTH_M / 2:
            continue  # put down on the rim or outside: nothing to compare with
        sim = make_simulator([key], geometries)
        sim.release(0, position, rotation)
        end = sim.placed_object(0)
        shifts.append(float(np.hypot(*(end.centre - box.centre)[[0, 2]])))
        inside.append(abs(end.centre[0]) <= BOX_WIDTH_M / 2 and abs(end.centre[2]) <= BOX_LENGTH_M / 2)
    assert len(shifts) >= 15
    assert np.mean(inside) >= 0.9
    assert np.median(shifts) < 0.03  # cm-level: the same place, seen from above


def test_a_replay_and_a_planned_episode_give_consistent_measures(data: tuple[list, dict]) -> None:
    from packseq.placement import LowestSpotBaseline

    scenes, geometries = data
    scene = max(scenes[:20], key=lambda s: len(s.placements))
    objects = [p.object for p in scene.placements]
    replay = run_episode(objects, RecordedPoses(scene), geometries, name=scene.name)
    policy = LowestSpotBaseline().fit(scenes[:30], geometries=geometries)
    planned = run_episode(objects, PolicyPoses(policy), geometries, name=scene.name)
    for result in (replay, planned):
        assert result.ok and [o.object for o in result.objects] == objects
        assert result.success == (result.at_rest and all(o.inside for o in result.objects))
        assert 0 < result.compactness < 1 and result.fill_height_m > 0
    # a policy resting every object on the box as simulated packs tighter and moves less than the overlapping
    # recorded poses (docs/simulation.md, "Why the replay falls short")
    assert planned.mean_displacement_m < replay.mean_displacement_m
    assert sum(o.inside for o in planned.objects) >= sum(o.inside for o in replay.objects) - 1


def test_recorded_releases_stay_near_the_recorded_poses_and_keep_the_objects_in(data: tuple[list, dict]) -> None:
    """Replays release at the recorded pose, moved the least (docs/simulation.md): most objects are let go within
    a few cm of where the person let go of them (lifts included), and nearly all stay in the box. Dropped straight
    down from above everything instead, a recorded pose overlapping a neighbour by a centimetre lands on it."""
    from packseq.sim.scene import SimParams

    scenes, geometries = data
    chosen = scenes[:: max(1, len(scenes) // 6)][:6]
    moves: dict[str, list[float]] = {"recorded": [], "drop": []}
    inside: dict[str, list[bool]] = {"recorded": [], "drop": []}
    for mode in moves:
        for scene in chosen:
            recorded = RecordedPoses(scene)
            keep: list = []
            result = run_episode(
                recorded.objects, recorded, geometries, params=SimParams(replay_release=mode), keep=keep
            )
            sim = keep[0]
            for i, (position, _) in enumerate(recorded.poses):
                released = sim.bodies[i].release_position
                assert released is not None
                moves[mode].append(float(np.linalg.norm(released - position)))
            inside[mode] += [o.inside for o in result.objects]
    assert np.median(moves["recorded"]) < 0.05 < np.median(moves["drop"])  # measured: 2.6 and 12.5 cm
    assert np.mean(inside["recorded"]) >= 0.9
    assert np.mean(inside["recorded"]) >= np.mean(inside["drop"])
