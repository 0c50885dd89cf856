"""BoxED loader: Dataset -> Participant -> Scene -> Placement, lazy trajectories, validation, to_frame.

See docs/data.md for the object model and the cleaning rule.
"""

from packseq.data.dataset import Dataset, SkippedScene
from packseq.data.poses import Pose
from packseq.data.scene import Anomaly, Event, InitialObject, Participant, Placement, Replacement, Scene
from packseq.data.trajectory import Trajectory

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
