"""Pack it for real: BoxED's box and objects in MuJoCo (extra ``packseq[sim]``; docs/simulation.md).

``run_episode`` packs objects in an order at the poses of a pose source (a placement policy, the person's
recording, a file); ``service_episode`` does it as a client of ``packseq serve``; ``PackingEnv`` is the
Gymnasium environment ``packseq/Packing-v0``. Importing this package needs no MuJoCo; using it does.
"""

from __future__ import annotations

import os
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering; read by mujoco when it is first imported

__all__ = [
    "EpisodeResult",
    "GivenPoses",
    "ObjectResult",
    "PackingEnv",
    "PolicyPoses",
    "RecordedPoses",
    "SimParams",
    "Simulator",
    "run_episode",
    "service_episode",
]

_WHERE = {
    "EpisodeResult": "packseq.sim.measures",
    "ObjectResult": "packseq.sim.measures",
    "GivenPoses": "packseq.sim.episode",
    "PolicyPoses": "packseq.sim.episode",
    "RecordedPoses": "packseq.sim.episode",
    "run_episode": "packseq.sim.episode",
    "SimParams": "packseq.sim.scene",
    "Simulator": "packseq.sim.engine",
    "service_episode": "packseq.sim.service",
    "PackingEnv": "packseq.sim.env",
}

ENV_ID = "packseq/Packing-v0"


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'packseq.sim' has no attribute {name!r}")


def _register() -> None:
    """Register ``packseq/Packing-v0`` with Gymnasium when it is installed (a no-op otherwise)."""
    try:
        import gymnasium
    except ImportError:
        return
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="packseq.sim.env:PackingEnv")


_register()
