"""Placement suggestions for a box holding 24 objects: time per suggestion in-process, every method.

    PACKSEQ_BOXED=../shared/boxed/Dataset .venv/bin/python bench/placement.py [--repeats 200]

Target (issue 14): the learned model suggests a pose for a 24-object box state in under 2 ms in-process. The
baselines (box centre, per-type mean, lowest free spot) are timed in the same run on the same states, and the
ratio learned / lowest-spot is printed (lowest spot searches the same windows without scoring them).

States: (1) ``synthetic``: 24 objects drawn from the catalogue (seeded) packed one by one with the lowest-spot
baseline, usually overfull, so most suggestions end in the exhaustive last-resort search; (2) ``recorded``: the
people's own boxes just before the last placement of the scenes with the most placements (22-23 objects in).
Each is timed for an object of every type in turn. Times are per suggestion: ``cold`` on a fresh copy of the
state (nothing cached: the per-state exact resting grids and distance fields are built inside the timing),
``warm`` repeated on the same state (what several suggestions on one box cost). CPU time of this process is
reported next to wall time, since the machine may be shared. ``build`` times turning 24 poses into a state
(bounding boxes + height maps), which a service does once per placement.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from packseq.data import Dataset
from packseq.data.heightmap import BoxState, place, scene_steps
from packseq.placement import fit_all


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=200, help="suggestions timed per method and object type")
    parser.add_argument("--states", type=int, default=3, help="states of each kind")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    root = os.environ.get("PACKSEQ_BOXED")
    if not root:
        print("set PACKSEQ_BOXED to a BoxED root", file=sys.stderr)
        return 1
    scenes = list(Dataset.open(root))
    t0 = time.perf_counter()
    methods = fit_all(scenes)
    fit_s = time.perf_counter() - t0
    lowest = methods["lowest-spot"]
    keys = sorted(lowest.geometries_)
    rng = np.random.default_rng(0)
    states, builds = [], []
    for _ in range(args.states):
        state = BoxState()
        for key in rng.choice(keys, size=24):
            s = lowest.suggest(str(key), state)
            state.add(place(lowest.geometry_of(str(key)), s.position, s.rotation))
        states.append(state)
        poses = [(p.object, p.position, p.rotation) for p in state.placed]
        t = time.perf_counter()
        for _ in range(20):
            rebuilt = BoxState()
            for key, pos, rot in poses:
                rebuilt.add(place(lowest.geometry_of(key), pos, rot))
        builds.append((time.perf_counter() - t) / 20)
    recorded = sorted(
        (st for sc in scenes for st in scene_steps(sc, lowest.geometries_)), key=lambda st: -len(st.state.placed)
    )[: args.states]
    sets = {"synthetic": states, "recorded": [st.state for st in recorded]}
    per: dict[str, dict[str, float]] = {}
    for name, m in methods.items():
        per[name] = {}
        for label, group in sets.items():
            for mode in ("cold", "warm"):
                if mode == "warm":
                    for state in group:  # build the per-state caches once
                        for key in keys:
                            m.suggest(key, state)
                wall, cpu, n = 0.0, 0.0, 0
                for _ in range(max(1, args.repeats // (len(keys) * len(group)))):
                    for state in group:
                        for key in keys:
                            box = state.copy() if mode == "cold" else state
                            t, c = time.perf_counter(), time.process_time()
                            m.suggest(key, box)
                            wall += time.perf_counter() - t
                            cpu += time.process_time() - c
                            n += 1
                per[name][f"{label}_{mode}_ms"] = round(wall / n * 1000, 4)
                per[name][f"{label}_{mode}_cpu_ms"] = round(cpu / n * 1000, 4)
    worst = max(per["learned"][f"{label}_cold_cpu_ms"] for label in sets)
    result = {
        "fit_s": round(fit_s, 2),
        "load_average": round(os.getloadavg()[0], 2),
        "recorded_objects_in_box": [len(st.state.placed) for st in recorded],
        "per_suggestion": per,
        "ms_build_state_24": round(float(np.mean(builds)) * 1000, 4),
        "ratio_learned_over_lowest_spot_recorded_cold_cpu": round(
            per["learned"]["recorded_cold_cpu_ms"] / per["lowest-spot"]["recorded_cold_cpu_ms"], 3
        ),
        "target_ms": 2.0,
        "meets_target_cpu_cold": worst < 2.0,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(
        f"fitted {len(methods)} methods on {len(scenes)} scenes in {fit_s:.1f} s "
        f"(load average {result['load_average']:.1f}); recorded states hold {result['recorded_objects_in_box']} objects"
    )
    print(f"{'method':>12}  " + "  ".join(f"{k[:-3]:>22}" for k in per["learned"]))
    for name, row in per.items():
        print(f"{name:>12}  " + "  ".join(f"{v:>22.3f}" for v in row.values()))
    print(f"building a 24-object state from poses: {result['ms_build_state_24']:.3f} ms")
    print(
        "learned / lowest-spot (recorded, cold, CPU): "
        f"{result['ratio_learned_over_lowest_spot_recorded_cold_cpu']:.2f}x;"
        f" target < 2 ms (worst cold CPU {worst:.2f} ms): {'met' if result['meets_target_cpu_cold'] else 'NOT met'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
