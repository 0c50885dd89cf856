"""CLI command: ``packseq view DATASET SCENE`` replays one demonstration in Rerun (extra ``packseq[view]``).

packseq view ../shared/boxed/Dataset p10_s1                   # spawns the native viewer
packseq view ../shared/boxed/Dataset p10_s1 --save p10_s1.rrd # writes a recording, no display
packseq view ../shared/boxed/Dataset p10_s1 --web             # serves the web viewer
packseq view ../shared/boxed/Dataset p10_s1 --model m.json --method greedy
"""

from __future__ import annotations

import difflib
import time
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from packseq.cli import _validate as v
from packseq.errors import InputError, PackseqError

if TYPE_CHECKING:
    from packseq.data import Dataset, Scene

__all__ = ["register", "view_command"]


def view_command(
    dataset: Path = typer.Argument(
        ...,
        help="A BoxED folder (one p<P>_s<S> sub-folder per scene).",
        callback=v.input_folder(what="a BoxED root with p<P>_s<S> scene folders"),
    ),
    scene: str = typer.Argument(..., help="Scene folder name, e.g. p10_s1."),
    save: Path | None = typer.Option(
        None, "--save", help="Write a .rrd recording instead of showing it.", callback=v.output_file()
    ),
    web: bool = typer.Option(False, "--web", help="Serve Rerun's web viewer (until Ctrl-C) instead of spawning it."),
    web_port: int = typer.Option(
        9090, "--web-port", help="Port of the web viewer with --web.", callback=v.integer(1, 65535)
    ),
    model: Path | None = typer.Option(
        None, "--model", "-m", help="Model file for the plan (default: packaged).", callback=v.input_file()
    ),
    method: str | None = typer.Option(None, "--method", help="Planning method (default: the model's)."),
    no_plan: bool = typer.Option(False, "--no-plan", help="Show only the person's order."),
    no_cache: bool = typer.Option(False, "--no-cache", help="Read the trajectories from the JSON files."),
    as_json: bool = typer.Option(False, "--json", help="Print what was logged as JSON."),
) -> None:
    """Replay one scene in Rerun: box, table, objects, trajectories, headset, picks and places, plan."""
    from packseq.cli._output import console, err_console, print_json
    from packseq.data import Dataset
    from packseq.view import log_scene, require_rerun
    from packseq.view.scene import blueprint

    rr = require_rerun()
    if save is not None and web:
        raise InputError("--save and --web: choose one (a file, or the web viewer)")
    if save is not None:
        _check_writable(save)
    ds = Dataset.open(dataset, skip_invalid=True)
    chosen = _find_scene(ds, scene)
    chosen_ds = ds.filter(lambda s: s.key == chosen.key).load_trajectories(skip_invalid=True, cache=not no_cache)
    # a broken trajectory drops the scene from chosen_ds: keep the scene and show what can be shown
    plan, plan_name, plan_problem = (None, "model", None) if no_plan else _plan(chosen, model, method)

    rec = rr.RecordingStream("packseq", recording_id=f"boxed-{chosen.name}")
    layout = blueprint(chosen, plan is not None)
    if save is not None:
        rec.save(save, default_blueprint=layout)
    url = None
    if web:
        uri = rec.serve_grpc(default_blueprint=layout)
        rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=uri)
        url = f"http://localhost:{web_port}/?url={uri}"
    elif save is None:
        rec.spawn(default_blueprint=layout)
    del chosen_ds
    logged = log_scene(rec, chosen, plan=plan, plan_name=plan_name)
    if plan_problem:
        logged.problems.append(plan_problem)
    rec.flush()
    if save is not None:
        rec.disconnect()
    result = {**logged.to_dict(), "output": str(save) if save else ("web" if web else "viewer"), "url": url}
    if as_json:
        print_json(result)
    else:
        where = f"saved to {save}" if save else (f"serving {url}" if web else "sent to the Rerun viewer")
        console.print(
            f"{chosen.name}: {len(logged.objects)} objects, {sum(logged.objects.values())} object poses, "
            f"{logged.headset} headset poses; {where}"
        )
    for problem in logged.problems:
        err_console.print(f"[yellow]note[/yellow] {problem}", highlight=False)
    if web:
        try:
            while True:
                time.sleep(1)
        except KeyboardInterrupt:
            return


def _check_writable(path: Path) -> None:
    if path.suffix.lower() != ".rrd":
        raise InputError(f"{path}: --save expects a .rrd file")
    if not path.parent.is_dir():
        raise InputError(f"{path}: folder {str(path.parent)!r} does not exist")
    # writability was checked by --save's callback (v.output_file), without leaving an empty file behind


def _find_scene(ds: Dataset, name: str) -> Scene:
    from packseq.data import layout

    names = [s.name for s in ds]
    key = layout.parse_scene_name(name)
    if key is not None and key in ds:
        return ds[key]
    for skipped in ds.skipped:
        if skipped.scene == name:
            raise InputError(f"scene {name!r} cannot be shown: {skipped.reason}")
    close = difflib.get_close_matches(name, names, n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else " (names look like p10_s1)"
    raise InputError(f"no scene {name!r} in {ds.root}{hint}")


def _plan(scene: Scene, model: Path | None, method: str | None) -> tuple[list[str] | None, str, str | None]:
    """The model's order for the objects the person packed, or a one-line reason it is not shown."""
    from packseq.planning import Planner

    try:
        planner = Planner(model, method=method) if method is not None else Planner(model)
        order = list(scene.order)
        plan = planner.plan(order).plan if order else []
    except PackseqError as exc:
        if model is not None or method is not None:
            raise
        return None, "model", f"plan not shown: {exc}"
    label = f"{model.stem if model else 'default model'} ({planner.method})"
    return plan, label, None


def register(app: typer.Typer) -> None:
    """Add this module's command to the root app."""
    app.command("view")(view_command)
