"""Placement suggestions for a box holding 24 objects: time per suggestion in-process, every method.

    PACKSEQ_BOXED=../shared/boxed/Dataset .venv/bin/python bench/placement.py [--repeats 200]

Target (issue 14): the learned model suggests a pose for a 24-object box state in under 2 ms in-process. The
baselines (box centre, per-type mean, lowest free spot) are timed in the same run on the same states, and the
ratio learned / lowest-spot is printed (lowest spot searches the same windows without scoring them).

States: (1) ``synthetic``: 24 objects drawn from the catalogue (seeded) packed one by one with the lowest-spot
baseline, usually overfull, so most suggestions end in the exhaustive last-resort search; (2) ``recorded``: the
people's own boxes just before the last placement of the scenes with the most placements (22-23 objects in).
Each is timed for an object of every type in turn. Times are per suggestion: ``cold`` on a fresh copy of the
state (``BoxState.copy`` carries only what ``BoxState.add`` keeps up to date as objects go in: the height maps,
the placed boxes' separating axes, the squared distance to the nearest centre and the raw face each object rests
on; everything a suggestion derives from the state, the exact resting grid of each footprint, window maxima,
distance fields, the face context and face scores, is built inside the timing), ``warm`` repeated on the same
state (what several suggestions on one box cost). CPU time of this process is reported next to wall time (mean,
p50, p95), since the machine may be shared. ``build`` times turning 24 poses into a state, ``add`` putting the
24th object into a 23-object state (what a service does once per placement, before the next cold suggestion).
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
    states, builds, adds = [], [], []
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
        before = BoxState()
        for key, pos, rot in poses[:-1]:
            before.add(place(lowest.geometry_of(key), pos, rot))
        last = place(lowest.geometry_of(poses[-1][0]), poses[-1][1], poses[-1][2])
        for _ in range(50):
            box = before.copy()
            c = time.process_time()
            box.add(last)
            adds.append(time.process_time() - c)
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
                wall, cpu = [], []
                for _ in range(max(1, args.repeats // (len(keys) * len(group)))):
                    for state in group:
                        for key in keys:
                            box = state.copy() if mode == "cold" else state
                            t, c = time.perf_counter(), time.process_time()
                            m.suggest(key, box)
                            wall.append(time.perf_counter() - t)
                            cpu.append(time.process_time() - c)
                for unit, times in (("ms", wall), ("cpu_ms", cpu)):
                    ms = np.array(times) * 1000
                    per[name][f"{label}_{mode}_{unit}"] = round(float(ms.mean()), 4)
                    per[name][f"{label}_{mode}_p50_{unit}"] = round(float(np.percentile(ms, 50)), 4)
                    per[name][f"{label}_{mode}_p95_{unit}"] = round(float(np.percentile(ms, 95)), 4)
    worst = max(per["learned"][f"{label}_cold_cpu_ms"] for label in sets)
    result = {
        "fit_s": round(fit_s, 2),
        "load_average": round(os.getloadavg()[0], 2),
        "recorded_objects_in_box": [len(st.state.placed) for st in recorded],
        "per_suggestion": per,
        "ms_build_state_24": round(float(np.mean(builds)) * 1000, 4),
        "cpu_ms_add_24th_p50": round(float(np.median(adds)) * 1000, 4),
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
    print("ms per suggestion, CPU (mean p50 p95) | wall (mean p50 p95)")
    cols = [f"{label}_{mode}" for label in sets for mode in ("cold", "warm")]
    print(f"{'method':>12}  " + "  ".join(f"{c:>36}" for c in cols))
    for name, row in per.items():
        cells = []
        for c in cols:
            cpu = " ".join(f"{row[f'{c}{q}_cpu_ms']:.2f}" for q in ("", "_p50", "_p95"))
            wall = " ".join(f"{row[f'{c}{q}_ms']:.2f}" for q in ("", "_p50", "_p95"))
            cells.append(f"{cpu} | {wall}")
        print(f"{name:>12}  " + "  ".join(f"{cell:>36}" for cell in cells))
    print(
        f"building a 24-object state from poses: {result['ms_build_state_24']:.3f} ms wall; adding the 24th object "
        f"to a 23-object state: {result['cpu_ms_add_24th_p50']:.3f} ms CPU (p50)"
    )
    print(
        "learned / lowest-spot (recorded, cold, CPU): "
        f"{result['ratio_learned_over_lowest_spot_recorded_cold_cpu']:.2f}x;"
        f" target < 2 ms (worst cold CPU {worst:.2f} ms): {'met' if result['meets_target_cpu_cold'] else 'NOT met'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
