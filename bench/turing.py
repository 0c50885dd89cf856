"""The Turing test on BoxED: the table of ``packseq evaluate --turing`` and its time.

    .venv/bin/python bench/turing.py [--dataset ../shared/boxed/Dataset] [--methods all] [--temperature T]

Target (issue 13): the whole ``evaluate --turing`` (every method, deterministic and sampled, 5 grouped folds)
under 2 minutes on a 2-core machine. Baseline, measured in the same run: the same methods fitted and drawn on
the same folds without any judge (what any per-method evaluation costs), so the ratio is the judges' share.
Wall and CPU seconds are both printed: on a machine shared with other work the CPU time is the stable figure.
Targets for the best sampler: judge AUC <= 0.60, τ to the person >= 0.45, τ profile mean within 0.03 of the
people's.
"""

from __future__ import annotations

import argparse
import os
import time

from packseq.evaluation import api
from packseq.evaluation.splits import grouped_folds
from packseq.evaluation.turing import evaluate_turing, resolve_turing_methods


def _timed(run):  # -> (result, wall s, cpu s)
    wall, cpu = time.perf_counter(), time.process_time()
    result = run()
    return result, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default=os.environ.get("PACKSEQ_BOXED", "../shared/boxed/Dataset"))
    parser.add_argument("--methods", default=None, help="comma-separated (default: every method and -sample)")
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--temperature", type=float, default=None)
    parser.add_argument("--skip-baseline", action="store_true")
    args = parser.parse_args()

    names = resolve_turing_methods(args.methods)
    scenes = api.load_scenes(args.dataset)
    folds = grouped_folds(scenes, args.folds)
    result, wall, cpu = _timed(lambda: evaluate_turing(folds, names, temperature=args.temperature))
    doc = result.to_json()
    print(f"{len(scenes)} scenes, {args.folds} participant-grouped folds, {len(names)} methods")
    columns = f"{'AUC':>6s} {'95% interval':>15s} {'p':>7s} {'AUC LR':>7s} {'tau':>6s} {'profile':>8s} {'T':>6s}"
    print(f"{'method':22s} {columns}")
    for name, f in doc["methods"].items():
        lo, hi = f["auc"]["ci95"]
        temperature = "-" if f["temperature"] is None else f"{f['temperature']:.3g}"
        print(
            f"{name:22s} {f['auc']['mean']:6.3f} [{lo:.3f}, {hi:.3f}] {f['p_value']:7.4f} "
            f"{f['auc_logistic']['mean']:7.3f} {f['kendall_tau']['mean']:6.3f} {f['profile']['mean']:8.3f} "
            f"{temperature:>6s}"
        )
    people = doc["people"]["profile"]
    print(f"{'people':22s} {'':6s} {'':15s} {'':7s} {'':7s} {'':6s} {people['mean']:8.3f}")
    print(f"evaluate --turing: {wall:.1f} s wall, {cpu:.1f} s CPU (target < 120 s on 2 cores)")
    if not args.skip_baseline:
        _, base_wall, base_cpu = _timed(
            lambda: evaluate_turing(folds, names, temperature=args.temperature, judges=())
        )
        print(
            f"baseline (fit and draw, no judge): {base_wall:.1f} s wall, {base_cpu:.1f} s CPU; "
            f"ratio {cpu / max(base_cpu, 1e-9):.2f}x CPU"
        )


if __name__ == "__main__":
    main()
