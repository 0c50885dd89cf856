"""Time the 24-object orientations figure (issue 12: under 10 s) against the polar layout it replaced.

    python bench/orientations.py [DATASET]     (default: $PACKSEQ_BOXED)

Reads the dataset once, then times, in the same run: the figure as packseq draws it (three dials per object in
one plain axes) and the baseline, the same segments in 72 polar axes (three per object), each drawn and saved as
a 150-dpi PNG. Prints wall and CPU seconds and the ratio baseline / packseq.
"""

from __future__ import annotations

import io
import os
import sys
import time

import numpy as np


def _timed(work):
    wall, cpu = time.perf_counter(), time.process_time()
    work()
    return time.perf_counter() - wall, time.process_time() - cpu


def _polar_baseline(display) -> None:
    from matplotlib.figure import Figure

    rows = int(np.ceil(len(display.objects) / 2))
    fig = Figure(figsize=(18.3, 3.05 * rows + 0.9), layout="constrained")
    axes = fig.subplots(rows, 6, subplot_kw={"projection": "polar"}, squeeze=False)
    for i, key in enumerate(display.objects):
        row, slot = divmod(i, 2)
        for j in range(3):
            ax = axes[row, 3 * slot + j]
            ax.vlines(np.radians(np.mod(display.angles_deg[key][:, j], 360)), 0, 1, alpha=0.2)
            ax.set_theta_direction(-1)
            ax.set_yticks([])
            ax.set_title(key, fontsize=10)
    fig.savefig(io.BytesIO(), format="png", dpi=150)


def main() -> None:
    from packseq.data import Dataset
    from packseq.plots import OrientationsDisplay

    root = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("PACKSEQ_BOXED")
    if not root:
        sys.exit("usage: python bench/orientations.py DATASET (or set PACKSEQ_BOXED)")
    dataset = Dataset.open(root)
    import matplotlib.backends.backend_agg  # imports are not part of either figure's time
    import matplotlib.figure  # noqa: F401
    build_wall, _ = _timed(lambda: OrientationsDisplay.from_dataset(dataset))
    display = OrientationsDisplay.from_dataset(dataset)
    print(f"{len(display.objects)} objects, {sum(display.counts.values())} placements; angles in {build_wall:.2f} s")
    new_wall, new_cpu = _timed(lambda: OrientationsDisplay.from_dataset(dataset).to_bytes("png", dpi=150))
    draw_wall, draw_cpu = _timed(lambda: display.to_bytes("png", dpi=150))
    old_wall, old_cpu = _timed(lambda: _polar_baseline(display))
    print(f"packseq (dials in plain axes): {new_wall:6.1f} s wall, {new_cpu:6.1f} s CPU  (target: under 10 s)")
    print(f"  of which drawing and PNG:    {draw_wall:6.1f} s wall, {draw_cpu:6.1f} s CPU")
    print(f"baseline (72 polar axes):      {old_wall:6.1f} s wall, {old_cpu:6.1f} s CPU")
    print(f"ratio baseline / packseq: {old_wall / new_wall:.1f}x wall, {old_cpu / new_cpu:.1f}x CPU")


if __name__ == "__main__":
    main()
