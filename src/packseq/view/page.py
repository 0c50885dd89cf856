"""A static scene page for the HTML report (no Rerun needed): one demonstration end to end.

Two SVG drawings: the order as a timeline (one bar per object from pick to place, on the scene's clock)
and a top view of the box after each placement (small multiples; each object's footprint is its bounding
box, turned by its place rotation and projected onto the box floor, in the normalised box frame).
"""

from __future__ import annotations

from html import escape
from typing import TYPE_CHECKING

import numpy as np

from packseq.data.export import BOX_INNER_M
from packseq.errors import DataError
from packseq.view import geometry

if TYPE_CHECKING:
    from packseq.data.scene import Placement, Scene

__all__ = ["box_steps_svg", "footprint", "scene_section", "timeline_svg"]


PALETTE = (
    "#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860", "#da8bc3", "#8c8c8c", "#ccb974", "#64b5cd",
)  # fmt: skip


def _label(key: str) -> str:
    return key.split(" ", 1)[1] if " " in key else key


def footprint(p: Placement) -> tuple[float, float, float, float]:
    """``(x0, z0, x1, z1)``: the object's footprint in the box, normalised coordinates (x, z in [-1, 1])."""
    half = np.array(geometry.object_size_m(p.object)) / 2
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    world = corners @ np.asarray(p.place.rotation, dtype=float).T  # object axes -> world
    box = world @ geometry.BOX_TO_WORLD  # world -> box frame (the inverse of a rotation is its transpose)
    width, length, _ = BOX_INNER_M
    x, z = float(p.place.translation[0]), float(p.place.translation[2])
    # half the extent in metres over half the box side: the half-extent in normalised units
    dx = (box[:, 0].max() - box[:, 0].min()) / width
    dz = (box[:, 2].max() - box[:, 2].min()) / length
    return (x - dx, z - dz, x + dx, z + dz)


def timeline_svg(scene: Scene, width: int = 760) -> str:
    """One bar per placed object, pick to place, labelled with its step and name."""
    rows = []
    for p in scene.placements:
        try:
            rows.append((p, p.trajectory.start_ms, p.trajectory.end_ms))
        except DataError:
            continue
    if not rows:
        return "<p>No trajectory could be read for this scene.</p>"
    t0 = min(r[1] for r in rows)
    t1 = max(r[2] for r in rows)
    span = max(t1 - t0, 1)
    left, right, row_h = 180, 20, 16
    plot_w = width - left - right
    height = row_h * len(rows) + 40
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" class="scene-timeline">']
    for i, (p, a, b) in enumerate(rows):
        y = 10 + i * row_h
        x0 = left + (a - t0) / span * plot_w
        x1 = left + (b - t0) / span * plot_w
        colour = PALETTE[p.step % len(PALETTE)]
        out.append(
            f'<text x="{left - 6}" y="{y + 11}" text-anchor="end" font-size="11">{p.step + 1}. '
            f"{escape(_label(p.object))}{' ↺' if p.replaced else ''}</text>"
            f'<rect x="{x0:.1f}" y="{y + 2}" width="{max(x1 - x0, 1.5):.1f}" height="{row_h - 5}" fill="{colour}">'
            f"<title>{escape(p.object)} ({p.unique_id}): {a / 1000:.2f}-{b / 1000:.2f} s</title></rect>"
        )
    axis_y = 10 + len(rows) * row_h + 4
    out.append(f'<line x1="{left}" y1="{axis_y}" x2="{left + plot_w}" y2="{axis_y}" stroke="#555"/>')
    step = max(5, int(np.ceil(span / 1000 / 8 / 5)) * 5)
    for s in range(0, int(span / 1000) + 1, step):
        x = left + s * 1000 / span * plot_w
        out.append(
            f'<line x1="{x:.1f}" y1="{axis_y}" x2="{x:.1f}" y2="{axis_y + 4}" stroke="#555"/>'
            f'<text x="{x:.1f}" y="{axis_y + 16}" text-anchor="middle" font-size="10">{(t0 / 1000 + s):.0f} s</text>'
        )
    out.append("</svg>")
    return "".join(out)


def box_steps_svg(scene: Scene, cell: int = 150) -> str:
    """The box from above after each placement: earlier objects grey, the new one in colour."""
    width, length, _ = BOX_INNER_M
    w = cell
    h = int(cell * length / width)
    cols = 5
    placements = list(scene.placements)
    if not placements:
        return "<p>Nothing was packed in this scene.</p>"
    n_rows = -(-len(placements) // cols)
    total_w, total_h = cols * (w + 10), n_rows * (h + 28)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{total_w}" height="{total_h}" class="scene-box">']
    boxes = [footprint(p) for p in placements]

    def sx(v: float, ox: float) -> float:  # normalised x in [-1, 1] -> pixels
        return ox + (v + 1) / 2 * w

    def sz(v: float, oy: float) -> float:
        return oy + (v + 1) / 2 * h

    for k, p in enumerate(placements):
        ox, oy = (k % cols) * (w + 10), (k // cols) * (h + 28) + 16
        out.append(
            f'<text x="{ox}" y="{oy - 4}" font-size="10">{k + 1}. {escape(_label(p.object))}</text>'
            f'<svg x="{ox}" y="{oy}" width="{w}" height="{h}" overflow="hidden">'  # clips each cell
            f'<rect x="0" y="0" width="{w}" height="{h}" fill="#f6f1e7"/>'
        )
        order = sorted(range(k + 1), key=lambda j: float(placements[j].place.translation[1]))  # low first
        for j in order:
            x0, z0, x1, z1 = boxes[j]
            colour = PALETTE[j % len(PALETTE)] if j == k else "#bbbbbb"
            opacity = "0.9" if j == k else "0.6"
            q = placements[j]
            out.append(
                f'<rect x="{sx(x0, 0):.1f}" y="{sz(z0, 0):.1f}" width="{(x1 - x0) / 2 * w:.1f}" '
                f'height="{(z1 - z0) / 2 * h:.1f}" fill="{colour}" fill-opacity="{opacity}" stroke="#333" '
                f'stroke-width="0.5"><title>{j + 1}. {escape(q.object)}, '
                f"height {q.place.translation[1]:.2f}</title></rect>"
            )
        out.append(f'<rect x="0" y="0" width="{w}" height="{h}" fill="none" stroke="#8a6d3b" stroke-width="2"/></svg>')
    out.append("</svg>")
    return "".join(out)


def scene_section(scene: Scene) -> str:
    """The report section for one scene: facts, the timeline, the box after each placement."""
    extra = []
    if scene.replacements:
        extra.append(f"{len(scene.replacements)} object(s) re-placed (↺)")
    if scene.left_on_table:
        extra.append(f"{len(scene.left_on_table)} left on the table")
    try:
        duration = f"{scene.duration_s:.1f} s"
    except DataError:
        duration = "unknown (a trajectory cannot be read)"
    facts = f"{len(scene.placements)} objects packed in {duration}" + (f"; {', '.join(extra)}" if extra else "")
    return (
        f'<section id="scene"><h2>One demonstration: {escape(scene.name)}</h2><p>{escape(facts)}. '
        "Top: each object from pick (first trajectory sample) to place (last). Bottom: the box seen from above "
        "after each placement (normalised box frame, width across, length down), the new object in colour; "
        "footprints are bounding boxes from the object attributes, turned by the place rotation. "
        f"Replay it: <code>packseq view DATASET {escape(scene.name)}</code>.</p>"
        f'<div class="scroll">{timeline_svg(scene)}</div><div class="scroll">{box_steps_svg(scene)}</div></section>'
    )
