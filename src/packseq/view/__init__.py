"""Replaying a BoxED scene in the Rerun viewer (extra ``packseq[view]``): see docs/view.md.

:func:`~packseq.view.scene.log_scene` writes one scene into a Rerun recording: the box, the table, the
initial layout, every object trajectory and the headset on the ``timeStamp`` timeline, a marker and a text
line per pick and place, the top-down image, and the person's order beside a model's plan.
"""

from packseq.view.scene import SceneLog, log_scene, require_rerun

__all__ = ["SceneLog", "log_scene", "require_rerun"]
