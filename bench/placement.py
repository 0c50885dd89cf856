"""Placement suggestions for a box holding 24 objects: time per suggestion in-process, every method.

    PACKSEQ_BOXED=../shared/boxed/Dataset .venv/bin/python bench/placement.py [--repeats 200]

Target (issue 14): the learned model suggests a pose for a 24-object box state in under 2 ms in-process. The
baselines (box centre, per-type mean, lowest free spot) are timed in the same run on the same states, and the
ratio learned / lowest-spot is printed (lowest spot searches the same windows without scoring them).

States: 24 objects drawn from the catalogue (seeded) are packed one by one with the lowest-spot baseline; the
state after all 24 is the one timed, for a 25th object of every type in turn. ``build`` also times turning 24
recorded poses into the state (bounding boxes + height map), which a service does once per placement.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from packseq.data import Dataset
from packseq.data.heightmap import BoxState, place
from packseq.placement import fit_all


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=200, help="suggestions timed per method and object type")
    parser.add_argument("--states", type=int, default=5, help="different 24-object states")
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
    per: dict[str, float] = {}
    for name, m in methods.items():
        for state in states:  # warm caches
            for key in keys:
                m.suggest(key, state)
        t = time.perf_counter()
        n = 0
        for state in states:
            for _ in range(max(1, args.repeats // len(keys))):
                for key in keys:
                    m.suggest(key, state)
                    n += 1
        per[name] = (time.perf_counter() - t) / n * 1000
    result = {
        "fit_s": round(fit_s, 2),
        "load_average": round(os.getloadavg()[0], 2),
        "ms_per_suggestion": {k: round(v, 4) for k, v in per.items()},
        "ms_build_state_24": round(float(np.mean(builds)) * 1000, 4),
        "ratio_learned_over_lowest_spot": round(per["learned"] / per["lowest-spot"], 3),
        "target_ms": 2.0,
        "meets_target": per["learned"] < 2.0,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(
        f"fitted {len(methods)} methods on {len(scenes)} scenes in {fit_s:.1f} s "
        f"(load average {result['load_average']:.1f})"
    )
    for name, ms in per.items():
        print(f"{name:>12}: {ms:.3f} ms per suggestion (24-object box state)")
    print(f"building a 24-object state from poses: {result['ms_build_state_24']:.3f} ms")
    print(
        f"learned / lowest-spot: {result['ratio_learned_over_lowest_spot']:.2f}x; target < 2 ms: "
        f"{'met' if result['meets_target'] else 'NOT met'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
