"""Reading every object trajectory of BoxED: packseq's loader against a plain json loader, in one run.

    .venv/bin/python bench/load.py [ROOT] [--repeat 5] [--workers N]

Part 2 (issue 16, ``--stats-only`` runs just this): ``packseq data stats ROOT --json`` as a whole
process, the second time (the cache filled by a first run in a fresh cache folder), against the BoxED
reference importer's approach as a whole process: a fresh ``python`` that ``json.load``s every JSON file
of every scene and computes the counts and durations. Interleaved, median of ``--repeat``; target >= 10x.

Target (issue 2): at least 5x faster than the plain loader, which ``json.load``s each trajectory file
and builds one Python object per pose (the issue measured ~1.9 s and 144 MB for all 263 scenes).

Both loaders read the same files: every ``<id>_trajectory.json`` of every scene (not the headset).
Times are interleaved (baseline, packseq, baseline, ...) after one untimed pass that warms the page
cache, and the median of ``--repeat`` runs is reported, with the best in brackets; packseq's time is
split into ``Dataset.open`` (metadata only) and ``load_trajectories`` (what the target is about).
Peak memory is measured in a fresh process per loader: the rise of the peak resident set size
(``ru_maxrss``) over the process's size after its imports, with the results still held, so that
pyarrow's and numpy's allocations are counted as well as Python objects.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

HEADSET = "main_camera_trajectory.json"


class PlainPose:
    """One pose as a Python object, the way a straightforward loader would keep it."""

    __slots__ = ("rotation", "time_ms", "translation")

    def __init__(self, time_ms: int, rotation: list[list[float]], translation: list[float]) -> None:
        self.time_ms = time_ms
        self.rotation = rotation
        self.translation = translation


def trajectory_files(root: Path) -> list[Path]:
    return [
        Path(entry.path, name)
        for entry in sorted(os.scandir(root), key=lambda e: e.name)
        if entry.is_dir()
        for name in sorted(os.listdir(entry.path))
        if name.endswith("_trajectory.json") and name != HEADSET
    ]


def plain_load(root: Path) -> list[list[PlainPose]]:
    """The baseline: json.load per file, one object per pose."""
    out = []
    for path in trajectory_files(root):
        with open(path) as fh:
            samples = json.load(fh)
        out.append([PlainPose(s["timeStamp"], s["rotation"], s["translation"]) for s in samples])
    return out


def packseq_load(root: Path, workers: int | None) -> tuple[object, float, float]:
    """packseq: open (metadata), then read every object trajectory; returns (dataset, open s, read s)."""
    from packseq.data import Dataset

    t0 = time.perf_counter()
    ds = Dataset.open(root)
    t1 = time.perf_counter()
    ds.load_trajectories(workers=workers)
    return ds, t1 - t0, time.perf_counter() - t1


def reference_stats(root: Path) -> None:
    """The reference importer's approach to ``data stats``: json.load every file, then count and time."""
    scenes = objects = 0
    durations = []
    for entry in sorted(os.scandir(root), key=lambda e: e.name):
        if not entry.is_dir():
            continue
        data = {}
        for name in sorted(os.listdir(entry.path)):
            if name.endswith(".json"):
                with open(os.path.join(entry.path, name)) as fh:
                    data[name] = json.load(fh)
        events = data.get("PickPlace_dataset.json", [])
        ids = {e["id"] for e in events}
        stamps = [s["timeStamp"] for i in ids for s in data.get(f"{i}_trajectory.json", [])]
        scenes += 1
        objects += len(ids)
        if stamps:
            durations.append((max(stamps) - min(stamps)) / 1000)
    print(json.dumps({"scenes": scenes, "placements": objects, "mean_s": sum(durations) / max(len(durations), 1)}))


def wall(argv: list[str], env: dict[str, str]) -> float:
    t = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)
    return time.perf_counter() - t


def stats_bench(root: Path, repeat: int) -> None:
    """The second ``packseq data stats`` as a whole process against the reference approach."""
    import tempfile

    src = str(Path(__file__).resolve().parents[1] / "src")
    env = dict(os.environ, PYTHONPATH=src + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("PACKSEQ_NO_CACHE", None)
    reference = [sys.executable, __file__, str(root), "--child", "reference-stats"]
    stats = [sys.executable, "-m", "packseq", "data", "stats", str(root), "--json"]
    with tempfile.TemporaryDirectory(prefix="packseq-cache-") as folder:
        env["PACKSEQ_CACHE"] = folder
        nocache = wall([*stats, "--no-cache"], env)
        first = wall(stats, env)
        for memo in Path(folder, "results").glob("*"):  # only the trajectory cache left
            memo.unlink()
        traj_only = wall(stats, env)
        second, base = [], []
        for _ in range(repeat):
            base.append(wall(reference, env))
            second.append(wall(stats, env))
        size = sum(f.stat().st_size for f in Path(folder).rglob("*") if f.is_file()) / 1e6
    med = statistics.median
    print(f"\nwhole process, data stats --json on {root} (cache folder {size:.1f} MB)")
    print(f"  reference approach (json.load per file)  {med(base):7.3f} s  (best {min(base):.3f}, median of {repeat})")
    print(f"  packseq data stats --no-cache            {nocache:7.3f} s")
    print(f"  packseq data stats, first (fills cache)  {first:7.3f} s")
    print(f"  packseq data stats, trajectory cache    {traj_only:7.3f} s")
    best = f"(best {min(second):.3f}, median of {repeat})"
    print(f"  packseq data stats, second               {med(second):7.3f} s  {best}")
    print(f"ratio, second data stats vs reference: {med(base) / med(second):5.1f}x faster  (target >= 10x)")


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def child(which: str, root: Path, workers: int | None, traced: bool) -> None:
    """Run one loader in this fresh process and print its memory figures (MB) as JSON.

    A one-scene warm-up first pages in the code (pyarrow's CSV reader is tens of MB of shared library),
    so the figures are about the data. ``traced`` measures allocations instead of the resident set:
    tracemalloc (Python objects and numpy arrays) plus pyarrow's memory pool high-water mark.
    """
    import tracemalloc

    import pyarrow as pa

    from packseq.data import Dataset

    first = trajectory_files(root)[0]
    if which == "baseline":
        with open(first) as fh:
            json.load(fh)
    else:
        Dataset.open(root).filter(lambda s: s.path == first.parent).load_trajectories()
    before = rss_mb()
    if traced:
        tracemalloc.start()
    arrow_before = pa.default_memory_pool().max_memory()
    kept = plain_load(root) if which == "baseline" else packseq_load(root, workers)
    if traced:
        peak = tracemalloc.get_traced_memory()[1] / 1e6
        arrow = (pa.default_memory_pool().max_memory() - arrow_before) / 1e6 if which == "packseq" else 0.0
        print(json.dumps({"peak_mb": peak + max(arrow, 0.0), "held": len(kept)}))
    else:
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3  # KiB on Linux
        print(json.dumps({"peak_mb": peak - before, "held": len(kept)}))


def memory(which: str, root: Path, workers: int | None, traced: bool) -> float:
    argv = [sys.executable, __file__, str(root), "--child", which]
    if workers:
        argv += ["--workers", str(workers)]
    if traced:
        argv += ["--traced"]
    out = subprocess.run(argv, check=True, capture_output=True, text=True).stdout
    return float(json.loads(out.strip().splitlines()[-1])["peak_mb"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    default = os.environ.get("PACKSEQ_BOXED", str(Path(__file__).resolve().parents[2] / "shared/boxed/Dataset"))
    parser.add_argument("root", nargs="?", default=default, type=Path)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--child", choices=["baseline", "packseq", "reference-stats"], help=argparse.SUPPRESS)
    parser.add_argument("--stats-only", action="store_true", help="Only the whole-process data stats part.")
    parser.add_argument("--traced", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child == "reference-stats":
        reference_stats(args.root)
        return
    if args.child:
        child(args.child, args.root, args.workers, args.traced)
        return
    if args.stats_only:
        stats_bench(args.root, args.repeat)
        return

    files = trajectory_files(args.root)
    size = sum(p.stat().st_size for p in files) / 1e6
    scenes = len({p.parent for p in files})
    print(f"{len(files)} object trajectory files, {size:.1f} MB, {scenes} scenes in {args.root}")
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    for p in files:  # warm the page cache for both loaders
        p.read_bytes()
    plain_load(args.root)  # and the interpreter
    packseq_load(args.root, args.workers)

    base, opened, read = [], [], []
    for _ in range(args.repeat):
        t = time.perf_counter()
        plain_load(args.root)
        base.append(time.perf_counter() - t)
        _, o, r = packseq_load(args.root, args.workers)
        opened.append(o)
        read.append(r)
    total = [o + r for o, r in zip(opened, read, strict=True)]
    med = statistics.median
    rss = {w: memory(w, args.root, args.workers, traced=False) for w in ("baseline", "packseq")}
    alloc = {w: memory(w, args.root, args.workers, traced=True) for w in ("baseline", "packseq")}

    def row(name: str, times: list[float], which: str | None = None) -> str:
        mem = f"{rss[which]:9.0f} MB {alloc[which]:9.0f} MB" if which else ""
        return f"  {name:36s} {med(times):7.3f} s  (best {min(times):.3f}){mem}"

    print(f"median of {args.repeat} interleaved runs{'':27s}time{'':22s}peak RSS  allocated")
    print(row("plain json.load + object per pose", base, "baseline"))
    print(row("packseq Dataset.open (metadata)", opened))
    print(row("packseq load_trajectories", read))
    print(row("packseq open + load_trajectories", total, "packseq"))
    print(f"ratio, trajectories:       {med(base) / med(read):5.1f}x faster  (target >= 5x)")
    print(f"ratio, including open:     {med(base) / med(total):5.1f}x faster")
    print(
        f"ratio, memory:             {rss['baseline'] / rss['packseq']:5.1f}x less peak RSS, "
        f"{alloc['baseline'] / alloc['packseq']:.1f}x less allocated"
    )
    stats_bench(args.root, args.repeat)


if __name__ == "__main__":
    main()
