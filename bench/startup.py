"""Whole-process times of packseq's commands, against a baseline measured in the same run.

    .venv/bin/python bench/startup.py [--runs 7] [--dataset $PACKSEQ_BOXED]

What a user waits for is the whole process: interpreter start, imports, work, exit. Each command runs
``--runs`` times (interleaved, so a burst of load on the machine hits every command alike) and the best run is
reported, with the median in brackets. Target (issue 11): ``packseq plan`` of 6 objects at most 4x
``python -c "import numpy"`` (packseq needs numpy; what is on top of it is packseq's own cost).
With a dataset, ``packseq data stats`` is compared with the BoxED reference importer's approach: a script
that ``json.load``s every file of every scene (it parses everything and summarises nothing, so it is a floor
for a plain-Python reader, not an equal). Commands run as ``python -m packseq.cli.main``, which is what the
``packseq`` script runs, with this checkout's ``src`` first on ``PYTHONPATH``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OBJECTS = ["cracker box", "sugar box", "bleach cleanser", "banana", "strawberry", "tomato soup can"]
REFERENCE_IMPORTER = """
import json, os, sys
root = sys.argv[1]
scenes = 0
for scene in sorted(os.listdir(root)):
    folder = os.path.join(root, scene)
    if not os.path.isdir(folder):
        continue
    scenes += 1
    for name in sorted(os.listdir(folder)):
        if name.endswith(".json"):
            with open(os.path.join(folder, name)) as f:
                json.load(f)
print(scenes)
"""


def commands(dataset: Path | None) -> dict[str, list[str]]:
    """Label -> argv; the first is the baseline of the ratios."""
    py = sys.executable
    cli = [py, "-m", "packseq.cli.main"]
    out = {
        'python -c "import numpy"': [py, "-c", "import numpy"],
        'python -c "pass"': [py, "-c", "pass"],
        "packseq plan (6 objects)": [*cli, "plan", *OBJECTS],
        "packseq --help": [*cli, "--help"],
    }
    if dataset is not None:
        out["packseq data stats DATASET"] = [*cli, "data", "stats", str(dataset)]
        out["reference importer (json.load per file)"] = [py, "-c", REFERENCE_IMPORTER, str(dataset)]
    return out


def run_once(argv: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    done = subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, check=False)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv[:4])} ... failed ({done.returncode}): {done.stderr.decode()[-500:]}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="runs of each command; the best is reported")
    default = os.environ.get("PACKSEQ_BOXED")
    parser.add_argument("--dataset", type=Path, default=Path(default) if default else None, help="a BoxED folder")
    args = parser.parse_args()
    dataset = args.dataset if args.dataset is not None and args.dataset.is_dir() else None
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    table = commands(dataset)
    for argv in table.values():  # warm the page cache and the bytecode caches; not timed
        run_once(argv, env)
    times: dict[str, list[float]] = {label: [] for label in table}
    for _ in range(args.runs):
        for label, argv in table.items():
            times[label].append(run_once(argv, env))

    best = {label: min(t) for label, t in times.items()}
    baseline = next(iter(best))
    print(f"whole-process times, best of {args.runs} (median in brackets), {os.cpu_count()} CPUs")
    width = max(map(len, best))
    for label, t in times.items():
        print(
            f"  {label:<{width}}  {best[label] * 1000:7.0f} ms  [{statistics.median(t) * 1000:7.0f}]"
            f"  {best[label] / best[baseline]:5.2f}x numpy import"
        )
    plan = best["packseq plan (6 objects)"] / best[baseline]
    print(f"packseq plan / numpy import: {plan:.2f}x (target <= 4x): {'ok' if plan <= 4 else 'MISSED'}")
    if dataset is not None:
        stats = best["packseq data stats DATASET"]
        ref = best["reference importer (json.load per file)"]
        print(f"packseq data stats / reference importer: {stats / ref:.2f}x ({dataset})")
    else:
        print("no dataset (set PACKSEQ_BOXED or --dataset): data stats not measured")


if __name__ == "__main__":
    main()
