"""The physics: objects rest where they are released, fall off the rim, weigh on what is under them."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from packseq.data.boxframe import BOX_HEIGHT_M, BOX_WIDTH_M
from packseq.data.faces import geometry
from packseq.sim.episode import GivenPoses, make_simulator, run_episode

EYE = np.eye(3)


def _geoms(*keys: str) -> dict:
    return {k: geometry(k) for k in keys}


def test_a_box_released_in_the_empty_box_rests_on_the_floor_where_it_was_put() -> None:
    g = _geoms("003 cracker box")
    sim = make_simulator(["003 cracker box"], g)
    assert sim.release(0, [0.05, 0.3, 0.0], EYE)  # released high: dropped to its resting height first
    obj = sim.placed_object(0)
    assert obj.bottom == pytest.approx(0.0, abs=0.002)
    assert obj.centre[0] == pytest.approx(0.05, abs=0.003) and obj.centre[2] == pytest.approx(0.0, abs=0.003)
    start = sim.bodies[0].release_position
    assert start is not None and start[1] - g["003 cracker box"].extents_m[1] / 2 == pytest.approx(
        sim.params.release_gap_m, abs=3e-4
    )


def test_an_object_stacked_on_another_rests_on_its_top() -> None:
    g = _geoms("003 cracker box", "004 sugar box")
    sim = make_simulator(["003 cracker box", "004 sugar box"], g)
    lying = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # the cracker box on its broad face
    sim.release(0, [0.0, 0.0, 0.0], lying)
    sim.release(1, [0.0, 0.0, 0.0], lying)
    below, above = sim.placed_object(0), sim.placed_object(1)
    assert above.bottom == pytest.approx(below.top, abs=0.003)


def test_a_load_on_a_fragile_object_is_the_weight_resting_on_it() -> None:
    keys = ["101 bread", "021 bleach cleanser"]
    g = _geoms(*keys)
    along_x = np.array([[0.0, 1, 0], [1.0, 0, 0], [0, 0, -1.0]])  # the bottle lying along the box's width
    result = run_episode(keys, GivenPoses(keys, [(np.zeros(3), EYE), (np.zeros(3), along_x)]), g)
    bread = result.objects[0]
    assert bread.fragility == 3
    assert bread.max_load_kg == pytest.approx(1.131, rel=0.1)  # the bleach bottle (YCB mass)
    assert bread.crushed and result.crushed == 1
    assert result.objects[1].max_load_kg == 0.0  # not fragile: not measured


def test_an_object_released_across_the_rim_can_end_outside_and_the_episode_fails() -> None:
    g = _geoms("013 apple")
    x = BOX_WIDTH_M / 2 + 0.02  # its centre beyond the wall, resting on the rim
    result = run_episode(["013 apple"], GivenPoses(["013 apple"], [(np.array([x, 0.0, 0.0]), EYE)]), g)
    apple = result.objects[0]
    assert apple.top_m > BOX_HEIGHT_M - 0.05 or not apple.inside
    assert result.success == (apple.inside and result.at_rest)


def test_measures_of_a_full_episode_are_consistent() -> None:
    from packseq.placement import LowestSpotBaseline
    from packseq.sim.episode import PolicyPoses

    keys = ["003 cracker box", "004 sugar box", "005 tomato soup can", "013 apple", "011 banana", "058 golf ball"]
    policy = LowestSpotBaseline().fit([], geometries={})
    for k in keys:
        policy.geometry_of(k)
    result = run_episode(keys, PolicyPoses(policy), policy.geometries_)
    assert [o.object for o in result.objects] == keys
    assert result.ok and result.sim_time_s > 0 and result.cpu_time_s > 0
    assert 0 < result.fill_height_m == max(o.top_m for o in result.objects if o.inside)
    assert result.fill_ratio == pytest.approx(result.fill_height_m / BOX_HEIGHT_M)
    assert 0 < result.compactness < 1
    assert result.success == (result.at_rest and all(o.inside for o in result.objects))


LYING = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # on its broad face: mesh x along box x, mesh z down


def test_a_recorded_release_pose_that_overlaps_nothing_is_kept_at_its_height() -> None:
    g = _geoms("003 cracker box")
    sim = make_simulator(["003 cracker box"], g)
    pose = np.array([0.05, 0.08, 0.0])
    sim.release(0, pose, LYING, recorded=True)
    assert sim.bodies[0].sources["release"] == "kept"
    assert np.allclose(sim.bodies[0].release_position, pose)  # let go in the air, as in VR ...
    assert sim.placed_object(0).bottom == pytest.approx(0.0, abs=0.003)  # ... it falls to the floor


def test_a_recorded_pose_overlapping_a_neighbour_sideways_slides_beside_it_rather_than_onto_it() -> None:
    keys = ["003 cracker box", "003 cracker box"]
    g = _geoms("003 cracker box")
    e = g["003 cracker box"].extents_m
    width, height = e[0], e[2]  # along box x, and up, when lying
    rest = height / 2  # origin height lying on the floor (origin at the centre)
    first = np.array([-width / 2 - 0.002, rest, 0.0])
    overlapping = np.array([width / 2 - 0.012, rest, 0.0])  # 1.2 cm into the first box, sideways
    for recorded, onto in ((True, False), (False, True)):
        sim = make_simulator(keys, g)
        sim.release(0, first, LYING, recorded=recorded)
        sim.release(1, overlapping, LYING, recorded=recorded)
        bottom = sim.placed_object(1).bottom
        released = sim.bodies[1].release_position
        assert released is not None
        if onto:  # dropped straight down from above everything, it is let go on the first box (and tips off)
            assert released[1] - rest > height - 0.005
        else:
            assert sim.bodies[1].sources["release"] == "slid"
            assert bottom == pytest.approx(0.0, abs=0.004)
            assert np.linalg.norm(sim.bodies[1].release_position - overlapping) < 0.02


def test_a_recorded_pose_sunk_into_the_top_of_an_object_is_lifted_by_the_overlap() -> None:
    keys = ["003 cracker box", "004 sugar box"]
    g = _geoms(*keys)
    sim = make_simulator(keys, g)
    low = g["003 cracker box"].extents_m[2]
    sim.release(0, [0.0, low / 2, 0.0], LYING, recorded=True)
    sunk = np.array([0.0, low + g["004 sugar box"].extents_m[2] / 2 - 0.015, 0.0])  # 1.5 cm into its top
    sim.release(1, sunk, LYING, recorded=True)
    b = sim.bodies[1]
    assert b.sources["release"] in ("lifted", "slid")
    assert np.linalg.norm(b.release_position - sunk) < 0.016  # the smallest move, not a drop from far above
    assert sim.placed_object(1).bottom == pytest.approx(sim.placed_object(0).top, abs=0.004)
