"""BoxED loader: Dataset -> Participant -> Scene -> Placement, lazy trajectories, validation, to_frame.

See docs/data.md for the object model and the cleaning rule.
"""

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from packseq.data.dataset import Dataset, SkippedScene
    from packseq.data.poses import Pose
    from packseq.data.scene import Anomaly, Event, InitialObject, Participant, Placement, Replacement, Scene
    from packseq.data.trajectory import Trajectory

_HOME = {
    "Dataset": "dataset",
    "SkippedScene": "dataset",
    "Pose": "poses",
    "Anomaly": "scene",
    "Event": "scene",
    "InitialObject": "scene",
    "Participant": "scene",
    "Placement": "scene",
    "Replacement": "scene",
    "Scene": "scene",
    "Trajectory": "trajectory",
}


def __getattr__(name: str) -> Any:
    """Import on first use, so ``packseq.data.cache`` can answer a cached run without numpy."""
    module = _HOME.get(name)
    if module is None:
        raise AttributeError(f"module 'packseq.data' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"packseq.data.{module}"), name)
    globals()[name] = value
    return value


__all__ = [
    "Anomaly",
    "Dataset",
    "Event",
    "InitialObject",
    "Participant",
    "Placement",
    "Pose",
    "Replacement",
    "Scene",
    "SkippedScene",
    "Trajectory",
]
