"""A simulated episode through a real ``packseq serve`` process: the service names the objects, the
simulation packs them and reports the heights it measured; a service that is down is a failed episode."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("httpx")

from packseq.cli.main import main
from packseq.data.boxframe import BOX_HEIGHT_M
from packseq.errors import SessionError
from packseq.placement import LowestSpotBaseline
from packseq.sim.service import service_episode
from tests.fixtures.factories import write_dataset
from tests.fixtures.server_support import ServerProcess, free_port

OBJECTS = ["003 cracker box", "021 bleach cleanser", "011 banana", "013 apple", "025 mug", "012 strawberry"]
TOKEN = "sim-test-token"


@pytest.fixture(scope="module")
def server():
    with ServerProcess("--token", TOKEN) as running:
        yield running


def _policy() -> LowestSpotBaseline:
    policy = LowestSpotBaseline().fit([], geometries={})
    for key in OBJECTS:
        policy.geometry_of(key)
    return policy


def test_an_episode_through_the_service_packs_what_it_names_and_reports_measured_heights(server) -> None:
    from packseq.client import Client

    policy = _policy()
    result = service_episode(server.url, OBJECTS, policy, policy.geometries_, token=TOKEN, name="svc")
    assert result.ok, result.error
    assert sorted(o.object for o in result.objects) == sorted(OBJECTS)
    log = result.extra
    assert log["suggested"] + log["policy"] == len(OBJECTS)
    # the service kept the session until the end: its placements are the heights the simulation measured
    with Client(server.url, token=TOKEN) as client, pytest.raises(SessionError):  # deleted when done
        client.get_session(log["session"])


def test_the_service_sees_the_measured_heights(server) -> None:
    """Run the loop by hand through the same client the episode uses and compare what the server stored."""
    from packseq.client import Client
    from packseq.sim.episode import make_simulator

    policy = _policy()
    sim = make_simulator(OBJECTS, policy.geometries_)
    with Client(server.url, token=TOKEN) as client:
        state = client.start_session(OBJECTS)
        sent = []
        while not state.done:
            obj = state.next[0]
            i = next(k for k, b in enumerate(sim.bodies) if b.obj.key == obj and not b.placed)
            s = policy.suggest(obj, sim.box_state())
            sim.release(i, s.position, s.rotation)
            height = float(sim.pose(i)[0][1] / BOX_HEIGHT_M)
            sent.append((obj, round(height, 5)))
            state = client.placed(state.id, obj, round(height, 5))
        stored = client.get_session(state.id).placed
        client.delete_session(state.id)
    assert [(o, pytest.approx(h)) for o, h in sent] == [(o, h) for o, h in stored]


def test_the_cli_runs_an_episode_through_the_service(server, tmp_path: Path, capsys) -> None:
    ds = write_dataset(tmp_path / "ds", participants=1, scenes_per_participant=1, seed=2)
    code = main(["sim", "run", str(ds), "p1_s1", "--service", server.url, "--token", TOKEN, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    doc = json.loads(out)
    assert doc["error"] is None and doc["extra"]["service"] == server.url and doc["n_objects"] >= 1


def test_a_service_that_is_down_is_a_failed_episode_not_a_traceback(tmp_path: Path, capsys) -> None:
    policy = _policy()
    url = f"http://127.0.0.1:{free_port()}"
    result = service_episode(url, OBJECTS, policy, policy.geometries_)
    assert not result.ok and not result.success and url in (result.error or "")
    ds = write_dataset(tmp_path / "ds", participants=1, scenes_per_participant=1, seed=2)
    code = main(["sim", "run", str(ds), "p1_s1", "--service", url])
    out, err = capsys.readouterr()
    assert code == 1 and err.count("\n") == 1 and err.startswith("error:") and "Traceback" not in err
    assert out == ""  # no empty results table before the error line
    code = main(["sim", "run", str(ds), "p1_s1", "--service", url, "--json"])
    out, err = capsys.readouterr()
    doc = json.loads(out)  # the failed episode is still recorded
    assert code == 1 and err.count("\n") == 1 and url in doc["error"] and doc["success"] is False


def test_a_wrong_token_is_a_failed_episode(server) -> None:
    policy = _policy()
    result = service_episode(server.url, OBJECTS, policy, policy.geometries_, token="wrong")
    assert not result.ok and "401" in (result.error or "")


def test_a_pose_refused_as_outside_the_box_is_sent_as_a_height_and_later_poses_still_go(server, monkeypatch) -> None:
    """One object really ends outside the box (released past the wall): the service refuses that pose
    (``invalid_pose``); the episode reports it by height only and keeps sending the next objects' poses."""
    import packseq.sim.service as svc
    from packseq.data.boxframe import BOX_WIDTH_M

    make = svc.make_simulator
    moved: list[str] = []  # the second object the service names is released past the wall

    def simulator(*args, **kw):
        sim = make(*args, **kw)
        release = sim.release
        calls = []

        def off_the_wall(i, position, rotation, **k):
            calls.append(i)
            if len(calls) == 2:
                moved.append(sim.bodies[i].obj.key)
                position = [BOX_WIDTH_M / 2 + 0.25, float(position[1]), float(position[2])]
            return release(i, position, rotation, **k)

        sim.release = off_the_wall
        return sim

    sent: list[tuple[str, bool, str | None]] = []
    placed = svc._Session.placed

    def spy(self, sid, obj, height, pose):
        try:
            out = placed(self, sid, obj, height, pose)
        except Exception as exc:
            sent.append((obj, pose is not None, getattr(exc, "code", None)))
            raise
        sent.append((obj, pose is not None, None))
        return out

    monkeypatch.setattr(svc, "make_simulator", simulator)
    monkeypatch.setattr(svc._Session, "placed", spy)
    policy = _policy()
    result = service_episode(server.url, OBJECTS, policy, policy.geometries_, token=TOKEN, name="svc")
    assert result.error is None, result.error
    outside = moved[0]
    assert result.extra["poses_refused"] == 1 and result.extra["pose_reports"] is True
    assert (outside, True, "invalid_pose") in sent and (outside, False, None) in sent
    after = sent[[o for o, *_ in sent].index(outside) + 2 :]
    assert after and all(with_pose and code is None for _, with_pose, code in after)
    assert not next(o for o in result.objects if o.object == outside).inside
