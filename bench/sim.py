"""The packing simulator: CPU time of one 20-object episode, and replaying the shared demonstrations.

    PACKSEQ_BOXED=../shared/boxed/Dataset .venv/bin/python bench/sim.py [--episodes 3] [--replay-limit 0]

Target (issue 15): one 20-object episode simulates in under 2 s of CPU. Its objects are the first 20 placements
of a recorded scene with at least 20, packed in the person's order at the lowest-spot baseline's poses. The
baseline, timed in the same run on the same episodes, is MuJoCo's own defaults (2 ms steps, 100 solver
iterations, pyramidal cones, no island sleeping) with packseq's settle checks: the ratio shows what the
settings of ``SimParams`` buy. Then every shared demonstration is replayed (the people's orders and poses) with
``--jobs`` processes: wall time and success rate (``--replay-limit N`` replays only the first N scenes).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=3, help="20-object episodes timed (different scenes)")
    parser.add_argument("--jobs", type=int, default=2, help="processes for the replay")
    parser.add_argument("--replay-limit", type=int, default=0, help="replay only the first N scenes (0 = all)")
    parser.add_argument("--no-baseline", action="store_true", help="skip the MuJoCo-defaults baseline")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    root = os.environ.get("PACKSEQ_BOXED")
    if not root:
        print("set PACKSEQ_BOXED to a BoxED root", file=sys.stderr)
        return 1

    from packseq.data import Dataset
    from packseq.placement import LowestSpotBaseline
    from packseq.sim.episode import PolicyPoses, run_episode
    from packseq.sim.runner import Job, compare_table, recorded, run_jobs
    from packseq.sim.scene import SimParams

    scenes = [s for s in Dataset.open(root, skip_invalid=True) if s.placements]
    policy = LowestSpotBaseline().fit(scenes)
    geometries = policy.geometries_
    big = [s for s in scenes if len(s.placements) >= 20][: args.episodes]
    tuned, default = SimParams(), SimParams(timestep=0.002, iterations=100, cone="pyramidal", impratio=1.0, sleep=False)
    rows = []
    for s in big:
        objects = [p.object for p in s.placements][:20]
        row = {"scene": s.name}
        for label, params in (("tuned", tuned), ("mujoco-defaults", default)):
            if label != "tuned" and args.no_baseline:
                continue
            r = run_episode(objects, PolicyPoses(policy), geometries, name=s.name, params=params)
            row[label] = {"cpu_s": round(r.cpu_time_s, 3), "sim_s": round(r.sim_time_s, 2), "success": r.success}
        rows.append(row)
    cpu = [r["tuned"]["cpu_s"] for r in rows]
    out = {"episode_20": rows, "episode_20_cpu_s_median": round(statistics.median(cpu), 3) if cpu else None}
    if not args.no_baseline and rows:
        base = statistics.median(r["mujoco-defaults"]["cpu_s"] for r in rows)
        out["episode_20_ratio_defaults_over_tuned"] = round(base / statistics.median(cpu), 2)

    replay = scenes[: args.replay_limit] if args.replay_limit else scenes
    jobs = [
        Job(s.name, "human", tuple(p.object for p in s.placements), str(s.participant), recorded(s)) for s in replay
    ]
    t0 = time.perf_counter()
    results = run_jobs(jobs, geometries, None, workers=args.jobs)
    wall = time.perf_counter() - t0
    summary = compare_table(results)["human"]
    out["replay"] = {
        "scenes": len(results),
        "jobs": args.jobs,
        "wall_s": round(wall, 1),
        "cpu_s": round(sum(r.cpu_time_s for r in results), 1),
        "success": summary["success"],
        "inside": summary["inside"],
        "errors": summary["errors"],
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    for r in rows:
        line = f"20-object episode {r['scene']}: {r['tuned']['cpu_s']:.2f} s CPU ({r['tuned']['sim_s']} s simulated)"
        if "mujoco-defaults" in r:
            line += f"; MuJoCo defaults {r['mujoco-defaults']['cpu_s']:.2f} s"
        print(line)
    if cpu:
        print(f"median 20-object episode: {out['episode_20_cpu_s_median']:.2f} s CPU (target < 2 s)", end="")
        ratio = out.get("episode_20_ratio_defaults_over_tuned")
        print(f"; MuJoCo defaults / tuned = {ratio}" if ratio else "")
    rp = out["replay"]
    print(
        f"replay of {rp['scenes']} demonstrations with --jobs {rp['jobs']}: {rp['wall_s']} s wall, "
        f"{rp['cpu_s']} s CPU; "
        f"success {rp['success']['mean']:.1%} {rp['success']['ci95']}, objects inside {rp['inside']['mean']:.1%}, "
        f"errors {rp['errors']}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
