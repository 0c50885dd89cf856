"""The slow parts of ``packseq report``'s optional sections, each behind its option and a progress bar:
``--placements`` (placement CV), ``--turing`` (the judge), ``--sim N`` (MuJoCo episodes, rendered).

A missing extra is one line naming its ``pip install`` before any work; a renderer that cannot start
(no OpenGL context) leaves the simulation section saying why, and the rest of the report is written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["check_extras", "placements_result", "sim_shots", "spread", "turing_result"]


def check_extras(*, turing: bool, sim: int) -> None:
    """Fail in one line before anything slow when an asked-for section's extra is missing."""
    from packseq._extras import require

    if turing:
        require("turing", "sklearn", feature="packseq report --turing")
    if sim:
        from packseq.sim.engine import _mujoco

        _mujoco()


def placements_result(dataset: Path, folds: int, skip_invalid: bool, show: bool) -> dict[str, Any]:
    """``packseq evaluate DATASET --placements --folds F``'s result (seed 0)."""
    from packseq.cli._output import progress
    from packseq.data import Dataset
    from packseq.placement.evaluation import evaluate_placements

    scenes = list(Dataset.open(dataset, skip_invalid=skip_invalid))
    with progress("evaluating placements", folds, show) as bar:
        return evaluate_placements(scenes, folds=folds, seed=0, progress=bar)


def turing_result(dataset: Path, folds: int, methods: str | None, skip_invalid: bool, show: bool) -> Any:
    """``packseq evaluate DATASET --turing --folds F [--methods M]``'s result (seed 0)."""
    from packseq.cli._output import progress
    from packseq.evaluation import api
    from packseq.evaluation.splits import grouped_folds
    from packseq.evaluation.turing import evaluate_turing, resolve_turing_methods

    names = resolve_turing_methods(methods)
    splits = grouped_folds(api.load_scenes(dataset, skip_invalid=skip_invalid), folds, seed=0)
    with progress("judging", len(splits) * len(names), show) as bar:
        advance = None if bar is None else (lambda description, step: bar(step, description))
        return evaluate_turing(splits, names, seed=0, progress=advance)


def spread(scenes: list[Any], n: int, first: str | None = None) -> list[Any]:
    """``n`` scenes spread evenly over the dataset (``first`` leads when given)."""
    chosen = [s for s in scenes if s.name == first]
    rest = [s for s in scenes if s.name != first]
    want = max(0, n - len(chosen))
    if want and rest:
        step = len(rest) / want
        picks = sorted({min(len(rest) - 1, int(i * step)) for i in range(want)})
        chosen += [rest[i] for i in picks]
    return chosen[:n]


def sim_shots(ds: Any, n: int, model_path: str | None, first: str | None, show: bool) -> tuple[Any, str]:
    """The rendered episodes of ``n`` scenes (or why there are none) and the command that reruns one of them.

    Orders: the ``--model`` file's default method (else the packaged model's); poses: its placement section,
    else lowest-spot fitted on the dataset (``sim run --placements auto``).
    """
    import shlex

    from packseq.cli._output import progress
    from packseq.data.faces import fit_geometries
    from packseq.errors import InputError
    from packseq.modelfile import default_model, load_model
    from packseq.sim.runner import fit_policy, shots

    scenes = [s for s in ds if s.placements]
    if not scenes:
        return "the dataset has no scene with a placement to simulate", ""
    model = load_model(model_path) if model_path is not None else default_model()
    method = str(model.default_method)
    policy, policy_name = fit_policy("auto", scenes, model)
    geometries = {**fit_geometries(scenes), **getattr(policy, "geometries_", {})}
    chosen = spread(scenes, n, first)
    root = shlex.quote(str(getattr(ds, "root", "DATASET")))
    model_option = f" --model {shlex.quote(model_path)}" if model_path is not None else ""
    command = f"packseq sim run {root} SCENE --method {method}{model_option}"
    with progress("simulating", 2 * len(chosen), show) as bar:
        try:
            done = shots(
                chosen,
                geometries,
                model=model,
                method=method,
                policy=policy,
                policy_name=policy_name,
                progress=None if bar is None else (lambda what: bar(1, f"simulating {what}")),
            )
        except InputError as exc:  # no OpenGL context: the section says so, the report is still written
            return str(exc), command
    return done, command
