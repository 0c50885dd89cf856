"""Logging one scene into a Rerun recording.

Entity paths (tests/test_view.py reads them back from a saved .rrd)::

    world                      view coordinates (Unity: X right, Y up, Z forward)
    world/box                  the box's inner volume (pose estimated, see packseq.view.geometry)
    world/table                the table top (extent estimated from the layout)
    world/initial/<i>          each object at its initial pose, labelled (static)
    world/objects/<step>       each packed object: its trajectory as a Transform3D per sample on the
                               ``timeStamp`` timeline (seconds since the scene started), and its box
    world/headset              the headset pose per sample (when the scene has one)
    world/events/pick|place    a marker at each pick (first sample) and place (last sample)
    log                        one text line per pick and place
    image/top_down             the top-down image (when the scene has one)
    order/person, order/model  the person's order and the model's plan
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from packseq.data.export import quaternions
from packseq.errors import DataError
from packseq.view import geometry

if TYPE_CHECKING:
    from packseq.data.scene import Scene

__all__ = ["SceneLog", "blueprint", "log_scene", "require_rerun"]


TIMELINE = "timeStamp"
PICK_COLOUR = (60, 140, 255)
PLACE_COLOUR = (255, 120, 40)
EXTRA = "pip install 'packseq[view]'"


def require_rerun() -> Any:
    """The ``rerun`` module, or an :class:`InputError` naming the extra to install."""
    from packseq._extras import require

    return require("view", "rerun", feature="packseq view")


@dataclass
class SceneLog:
    """What was logged, and what could not be (each a one-line reason)."""

    scene: str
    objects: dict[str, int] = field(default_factory=dict)
    """Entity path -> number of poses logged."""
    headset: int = 0
    start_ms: int | None = None
    end_ms: int | None = None
    problems: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "scene": self.scene,
            "objects": self.objects,
            "headset_poses": self.headset,
            "start_ms": self.start_ms,
            "end_ms": self.end_ms,
            "problems": self.problems,
        }


def _label(key: str) -> str:
    return key.split(" ", 1)[1] if " " in key else key


def _seconds(ms: np.ndarray) -> np.ndarray:
    return np.asarray(ms, dtype=np.float64) / 1000.0


def blueprint(scene: Scene, has_plan: bool) -> Any:
    """The layout: the 3D scene large (seen from behind the person's mean head position when known), the orders,
    image and event log beside it, the ``timeStamp`` timeline selected."""
    import rerun.blueprint as rrb

    try:
        origin = geometry.box_origin(scene.placements)
    except DataError:
        origin = geometry.DEFAULT_BOX_ORIGIN.copy()
    target, _ = geometry.table_extent(scene, origin)
    eye = target + np.array([0.0, 1.4, -0.9])
    try:
        if scene.headset_trajectory is not None:  # behind the person's mean head position, looking at the table
            eye = target + 1.8 * (scene.headset_trajectory.translations.mean(axis=0) - target)
    except DataError:
        pass
    view = rrb.Spatial3DView(
        origin="world",
        name="scene",
        eye_controls=rrb.EyeControls3D(position=eye, look_target=target, eye_up=[0.0, 1.0, 0.0]),
    )
    side: list[Any] = [rrb.TextDocumentView(origin="order/model" if has_plan else "order/person", name="orders")]
    if scene.has_image:
        side.append(rrb.Spatial2DView(origin="image/top_down", name="top-down image"))
    side.append(rrb.TextLogView(origin="log", name="picks and places"))
    return rrb.Blueprint(
        rrb.Horizontal(view, rrb.Vertical(*side), column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=TIMELINE, state="expanded"),
    )


def log_scene(rec: Any, scene: Scene, *, plan: Sequence[str] | None = None, plan_name: str = "model") -> SceneLog:
    """Log ``scene`` into the recording stream ``rec``; problems with one part leave the others logged."""
    rr = require_rerun()
    out = SceneLog(scene.name)
    rec.log("world", rr.ViewCoordinates.RUF, static=True)  # Unity: left-handed, X right, Y up, Z forward

    good = []
    for p in scene.placements:
        try:
            p.trajectory  # noqa: B018 - read it now, to report a broken file once
            good.append(p)
        except DataError as exc:
            out.problems.append(f"{scene.name} step {p.step} ({p.object}): trajectory not shown: {exc}")
    origin = geometry.box_origin(good)
    _log_box_and_table(rr, rec, scene, origin)
    _log_initial(rr, rec, scene)
    for p in good:
        _log_object(rr, rec, p, out)
    _log_events(rr, rec, good)
    _log_headset(rr, rec, scene, out)
    _log_image(rr, rec, scene, out)
    _log_orders(rr, rec, scene, plan, plan_name)
    stamps = [t for p in good for t in (p.trajectory.start_ms, p.trajectory.end_ms)]
    if stamps:
        out.start_ms, out.end_ms = min(stamps), max(stamps)
    return out


def _log_box_and_table(rr: Any, rec: Any, scene: Scene, origin: np.ndarray) -> None:
    half = geometry.box_half_sizes_world()
    rec.log(
        "world/box",
        rr.Boxes3D(
            centers=[origin + np.array([0.0, half[1], 0.0])], half_sizes=[half], labels=["box"], colors=[(150, 110, 60)]
        ),
        static=True,
    )
    centre, table_half = geometry.table_extent(scene, origin)
    rec.log(
        "world/table",
        rr.Boxes3D(
            centers=[centre], half_sizes=[table_half], labels=["table"], colors=[(120, 120, 120)], fill_mode="solid"
        ),
        static=True,
    )


def _log_initial(rr: Any, rec: Any, scene: Scene) -> None:
    for i, o in enumerate(scene.initial):
        size = np.array(geometry.object_size_m(o.object))
        rec.log(
            f"world/initial/{i}",
            rr.Boxes3D(
                centers=[o.pose.translation],
                half_sizes=[size / 2],
                quaternions=[rr.Quaternion(xyzw=quaternions(o.pose.rotation[None])[0])],
                labels=[_label(o.object)],
                colors=[(180, 180, 180)],
            ),
            static=True,
        )


def _log_object(rr: Any, rec: Any, p: Any, out: SceneLog) -> None:
    t = p.trajectory
    path = f"world/objects/{p.step}"
    size = np.array(geometry.object_size_m(p.object))
    rec.log(
        path,
        rr.Boxes3D(half_sizes=[size / 2], labels=[f"{p.step + 1}. {_label(p.object)}"], colors=[(90, 200, 90)]),
        static=True,
    )
    rec.send_columns(
        path,
        indexes=[rr.TimeColumn(TIMELINE, duration=_seconds(t.timestamps_ms))],
        columns=rr.Transform3D.columns(translation=t.translations, quaternion=quaternions(t.rotations)),
    )
    out.objects[path] = len(t)


def _log_events(rr: Any, rec: Any, good: Sequence[Any]) -> None:
    for p in good:
        t = p.trajectory
        name = f"{p.step + 1}. {_label(p.object)} ({p.unique_id})"
        for kind, ms, where, colour in (
            ("pick", t.start_ms, t.translations[0], PICK_COLOUR),
            ("place", t.end_ms, t.translations[-1], PLACE_COLOUR),
        ):
            rec.set_time(TIMELINE, duration=ms / 1000.0)
            rec.log(f"world/events/{kind}", rr.Points3D([where], radii=[0.015], colors=[colour], labels=[name]))
            rec.log("log", rr.TextLog(f"{kind} {name} at {ms / 1000:.2f} s", level="INFO"))
    rec.reset_time()


def _log_headset(rr: Any, rec: Any, scene: Scene, out: SceneLog) -> None:
    if not scene.has_headset:
        out.problems.append(f"{scene.name}: no headset file (main_camera_trajectory.json); headset not shown")
        return
    try:
        t = scene.headset_trajectory
    except DataError as exc:
        out.problems.append(f"{scene.name}: headset not shown: {exc}")
        return
    assert t is not None
    rec.log("world/headset", rr.Boxes3D(half_sizes=[[0.09, 0.05, 0.06]], labels=["headset"]), static=True)
    rec.send_columns(
        "world/headset",
        indexes=[rr.TimeColumn(TIMELINE, duration=_seconds(t.timestamps_ms))],
        columns=rr.Transform3D.columns(translation=t.translations, quaternion=quaternions(t.rotations)),
    )
    out.headset = len(t)


def _log_image(rr: Any, rec: Any, scene: Scene, out: SceneLog) -> None:
    if not scene.has_image:
        out.problems.append(f"{scene.name}: no top-down image (top-down.png); image not shown")
        return
    try:
        image = scene.image
    except DataError as exc:
        out.problems.append(f"{scene.name}: image not shown: {exc}")
        return
    assert image is not None  # has_image
    rec.log("image/top_down", rr.Image(np.asarray(image.convert("RGB"))), static=True)


def _log_orders(rr: Any, rec: Any, scene: Scene, plan: Sequence[str] | None, plan_name: str) -> None:
    from itertools import zip_longest

    person = "\n".join(f"{i + 1}. {k}" for i, k in enumerate(scene.order))
    doc = rr.TextDocument(f"## The person's order\n\n{person}\n", media_type="text/markdown")
    rec.log("order/person", doc, static=True)
    if plan is None:
        return
    pairs = list(zip_longest(scene.order, plan, fillvalue=""))
    rows = "\n".join(f"| {i + 1} | {a} | {b} |{' same' if a == b else ''}" for i, (a, b) in enumerate(pairs))
    same = sum(a == b for a, b in pairs)
    text = (
        f"## The {plan_name}'s plan beside the person's order\n\n{same} of {len(scene.order)} at the same step\n\n"
        f"| step | person | {plan_name} |\n|---|---|---|\n{rows}\n"
    )
    rec.log("order/model", rr.TextDocument(text, media_type="text/markdown"), static=True)
