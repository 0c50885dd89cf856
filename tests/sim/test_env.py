"""``packseq/Packing-v0`` is a valid Gymnasium environment and its reward says what the docs say."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("mujoco")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import packseq.sim  # noqa: E402  (registers the environment)
from packseq.catalogue import CATALOGUE  # noqa: E402

OBJECTS = ["cracker box", "banana", "mug", "apple"]


def test_the_registered_environment_passes_the_gymnasium_checker() -> None:
    env = gymnasium.make(packseq.sim.ENV_ID, objects=OBJECTS)
    check_env(env.unwrapped, skip_render_check=True)


def test_the_pose_action_mode_passes_the_checker_too() -> None:
    check_env(packseq.sim.PackingEnv(n_objects=3, action_mode="pose"), skip_render_check=True)


def test_an_episode_ends_when_every_object_is_in_and_scores_success_and_compactness() -> None:
    env = packseq.sim.PackingEnv(OBJECTS)
    obs, info = env.reset(seed=0)
    assert obs["remaining"].sum() == 4 and obs["box"][2] == 0
    keys = CATALOGUE.keys
    obs, reward, terminated, truncated, info = env.step(keys.index("004 sugar box"))  # not in this episode
    assert reward == -1.0 and info["invalid"] and not terminated
    total, terminated = 0.0, False
    for name in ("003 cracker box", "025 mug", "013 apple", "011 banana"):
        obs, reward, terminated, truncated, info = env.step(keys.index(name))
        total += reward
    assert terminated and not truncated
    episode = info["episode"]
    assert obs["remaining"].sum() == 0 and obs["box"][2] == 1.0
    assert episode["n_objects"] == 4
    step_part = reward - float(episode["success"]) - episode["compactness"]  # the last step's own penalties
    assert step_part <= 1e-9
    assert episode["success"] == (episode["inside"] == 4 and episode["at_rest"])
    assert np.isfinite(total)
