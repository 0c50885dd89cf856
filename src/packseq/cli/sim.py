"""CLI commands: ``packseq sim run | replay | compare``: pack boxes in MuJoCo (extra ``packseq[sim]``).

packseq sim run ../shared/boxed/Dataset p10_s1                       # replay one demonstration
packseq sim run ../shared/boxed/Dataset p10_s1 --method beam-3 --image box.png --video box.gif
packseq sim run ../shared/boxed/Dataset p10_s1 --service http://127.0.0.1:8000
packseq sim replay ../shared/boxed/Dataset --jobs 2
packseq sim compare ../shared/boxed/Dataset --methods human,attributes,attributes-sample --model placed.json
"""

from __future__ import annotations

import difflib
import sys
from pathlib import Path
from typing import Any

import typer

from packseq.cli import _validate as v
from packseq.errors import InputError

__all__ = ["compare_command", "register", "replay_command", "run_command"]

sim_app = typer.Typer(
    name="sim", help="Pack boxes in a MuJoCo simulation: replays, plans, a service.", no_args_is_help=True
)

DEFAULT_METHODS = "human,beam-3,attributes,attributes-sample,position,random,heavy-first"

_DATASET = typer.Argument(
    ..., help="A BoxED folder (one p<P>_s<S> sub-folder per scene).", callback=v.input_folder(what="a BoxED root")
)
_MODEL = typer.Option(
    None, "--model", "-m", help="Model file for the orders (default: packaged).", callback=v.input_file()
)
_MESHES = typer.Option(
    None,
    "--meshes",
    help="Folder of one <id>.obj per object (mesh frame, m) instead of primitives.",
    callback=v.input_folder(what="a folder of .obj meshes"),
)
_JOBS = typer.Option(
    1, "--jobs", "-j", help="Worker processes (one episode each at a time).", callback=v.integer(1, 256)
)
_PLACEMENTS = typer.Option(
    "auto",
    "--placements",
    help="Poses of planned orders: auto (the model's placement section, else lowest-spot), learned, lowest-spot, "
    "centre, type-mean (fitted on DATASET); for sim run also a JSON file of {object, position, quaternion}, "
    "which defines the objects and their order (no --method).",
)
_SNAP = typer.Option(
    0.0,
    "--snap",
    help="Replays: drop each object straight down at its recorded x, z, moved up to this far (m) to rest "
    "near its recorded height (0 = release at the recorded pose, moved the least to clear an overlap).",
    callback=v.number(0.0, 0.1),
)
_SKIP = typer.Option(
    False,
    "--skip-invalid",
    help="Skip malformed scenes (each is named on stderr and under skipped_scenes in the JSON) instead of failing.",
)
_JSON = typer.Option(False, "--json", help="Print the results as JSON.")
_PROGRESS = typer.Option(True, "--progress/--no-progress", help="Show a progress bar on a terminal.")


def _sim() -> None:
    from packseq.sim.engine import _mujoco

    _mujoco()


def _open(dataset: Path, skip_invalid: bool) -> Any:
    """The dataset: a broken scene is a one-line error, or with ``--skip-invalid`` skipped and named on stderr."""
    from packseq.data import Dataset

    ds = Dataset.open(dataset, skip_invalid=skip_invalid)
    for s in ds.skipped:
        print(f"skipped {s.scene}: {s.reason}", file=sys.stderr)
    return ds


def _skipped(ds: Any) -> list[dict[str, str]]:
    """The JSON's ``skipped_scenes``: the entries of the root not loaded, as ``packseq data`` lists them."""
    return [{"scene": s.scene, "reason": s.reason} for s in ds.skipped]


IMAGE_SUFFIXES = (".png",)
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")


def _check_suffix(option: str, path: Path | None, allowed: tuple[str, ...]) -> None:
    """Refuse an extension whose format is not written (rather than PNG data under a .jpg name), as ``plot`` does."""
    if path is None:
        return
    suffix = path.suffix.lower()
    if suffix not in allowed:
        raise InputError(
            f"{option} {path}: unknown output extension {suffix or '(none)'!r}; expected one of {', '.join(allowed)}"
        )


def _scene(ds: Any, name: str) -> Any:
    for s in ds:
        if s.name == name:
            return s
    for skipped in ds.skipped:
        if skipped.scene == name:
            raise InputError(f"scene {name!r} cannot be simulated: {skipped.reason}")
    close = difflib.get_close_matches(name, [s.name for s in ds], n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else " (names look like p10_s1)"
    raise InputError(f"no scene {name!r} in {ds.root}{hint}")


def _select(ds: Any, scenes: str | None) -> list[Any]:
    chosen = [s for s in ds if s.placements]
    if scenes:
        wanted = [n.strip() for n in scenes.split(",") if n.strip()]
        if not wanted:
            raise InputError("--scenes: expected comma-separated scene names such as p1_s1,p2_s1")
        chosen = [_scene(ds, n) for n in wanted]
        empty = [s.name for s in chosen if not s.placements]
        if empty:
            raise InputError(f"--scenes: {', '.join(empty)} has no placement to simulate")
    if not chosen:
        raise InputError(f"{ds.root}: no scene with a placement to simulate")
    return chosen


def _check_meshes(meshes: Path | None, scenes: list[Any]) -> None:
    """A mesh folder must hold a usable .obj for every object to simulate: checked before any episode."""
    if meshes is None:
        return
    from packseq.sim.objects import build_objects

    build_objects(sorted({p.object for s in scenes for p in s.placements}), {}, meshes)


def _geometries(scenes: list[Any]) -> Any:
    from packseq.data.faces import fit_geometries

    return fit_geometries(scenes)


def _model(model: Path | None) -> Any:
    from packseq.modelfile import default_model, load_model

    return load_model(model) if model is not None else default_model()


def _policy(name: str, ds: Any, model: Any) -> tuple[Any, str]:
    from packseq.sim.runner import POLICIES, fit_policy

    key = name.strip().lower()
    if key not in POLICIES:
        raise InputError(f"--placements: unknown placement policy {name!r}; expected one of {', '.join(POLICIES)}")
    return fit_policy(key, [s for s in ds if s.placements], model)


def _progress_run(
    jobs: list[Any], geometries: Any, policy: Any, workers: int, show: bool, label: str, **kw: Any
) -> Any:
    from packseq.cli._output import progress
    from packseq.sim.runner import run_jobs

    with progress(label, len(jobs), show) as bar:
        return run_jobs(jobs, geometries, policy, workers=workers, progress=bar, **kw)


# --- sim run ---------------------------------------------------------------------------------------------


@sim_app.command("run")
def run_command(
    dataset: Path = _DATASET,
    scene: str = typer.Argument(..., help="Scene folder name, e.g. p10_s1: its objects are packed."),
    method: str = typer.Option(
        "human", "--method", help="Order: human (the person's), heavy-first, or a planning method."
    ),
    placements: str = _PLACEMENTS,
    model: Path | None = _MODEL,
    meshes: Path | None = _MESHES,
    snap: float = _SNAP,
    service: str | None = typer.Option(None, "--service", help="Run the episode as a client of packseq serve at URL."),
    token: str | None = typer.Option(None, "--token", envvar="PACKSEQ_TOKEN", help="Bearer token for --service."),
    image: Path | None = typer.Option(
        None,
        "--image",
        help="Write a perspective and a top PNG: PATH and PATH with -top before .png (box.png, box-top.png).",
        callback=v.output_file(),
    ),
    video: Path | None = typer.Option(
        None, "--video", help="Write a .gif or .mp4 of the episode.", callback=v.output_file()
    ),
    seed: int = typer.Option(
        0, "--seed", help="Seed of random and sampled orders (mixed with the scene's name).", callback=v.integer(0)
    ),
    skip_invalid: bool = _SKIP,
    as_json: bool = _JSON,
) -> None:
    """Pack one scene's objects: the person's order and poses (replay), or a method's order with a policy's poses."""
    from packseq.cli._output import console, print_json
    from packseq.sim.episode import PolicyPoses, RecordedPoses, load_poses, run_episode
    from packseq.sim.runner import HEAVY_FIRST, HUMAN, check_method, order_for, scene_seed

    _sim()
    if video is not None and video.suffix.lower() not in (".gif", ".mp4"):
        raise InputError(f"--video {video}: expected a .gif or .mp4 file name")
    _check_suffix("--image", image, IMAGE_SUFFIXES)
    for option, path in (("--image", image), ("--video", video)):
        if path is not None and path.exists() and not path.is_file():
            raise InputError(f"{option} {path}: not a regular file; images are written to a file such as box.png")
    method_key = method.strip().lower()
    file_poses = Path(placements).suffix.lower() == ".json" or Path(placements).is_file()
    if file_poses and method_key != HUMAN:
        raise InputError(
            f"--method {method}: a --placements file defines the objects and their order; "
            "give --method or a poses file, not both"
        )
    if file_poses and service is not None:
        raise InputError("--placements FILE: the service orders the objects and gives poses; drop it with --service")
    if snap > 0 and (method_key != HUMAN or placements != "auto" or service is not None):
        raise InputError(
            "--snap applies to recorded poses only (a replay: --method human, --placements auto, no --service)"
        )
    ds = _open(dataset, skip_invalid)
    chosen = _scene(ds, scene)
    if not chosen.placements:
        raise InputError(f"scene {chosen.name!r} has no placement to simulate")
    _check_meshes(meshes, [chosen])
    objects = [p.object for p in chosen.placements]
    the_model = None
    if method_key not in (HUMAN, HEAVY_FIRST) or (placements == "auto" and (method_key != HUMAN or service)):
        the_model = _model(model)
    if method_key not in (HUMAN, HEAVY_FIRST):
        method_key = check_method(method_key, sorted(getattr(the_model, "families", None) or {}))
    geometries = _geometries([s for s in ds if s.placements])
    policy, policy_name = (None, "recorded")
    if file_poses:
        given = load_poses(Path(placements), geometries)
        poses: Any = given
        objects = given.objects
    elif method_key == HUMAN and service is None and placements == "auto":
        poses = RecordedPoses(chosen, snap)
    else:
        policy, policy_name = _policy(placements, ds, the_model)
        geometries = {**geometries, **getattr(policy, "geometries_", {})}
        poses = PolicyPoses(policy, policy_name)
    if not file_poses and method_key != HUMAN:
        objects = order_for(method_key, objects, the_model, seed=scene_seed(seed, chosen.name))
    kept: list[Any] = []
    recorder: list[Any] = []

    def watch(sim: Any) -> Any:
        from packseq.sim.render import Recorder

        recorder.append(Recorder(sim))
        return recorder[0]

    if service is not None:
        from packseq.sim.service import service_episode

        if policy is None:
            policy, policy_name = _policy("lowest-spot" if placements == "auto" else placements, ds, the_model)
        result = service_episode(
            service,
            objects,
            policy,
            geometries,
            token=token,
            name=chosen.name,
            method=f"service:{method_key}",
            meshes=meshes,
            keep=kept,
            watch=watch if video else None,
        )
    else:
        result = run_episode(
            objects,
            poses,
            geometries,
            name=chosen.name,
            method=method_key,
            meshes=meshes,
            keep=kept,
            watch=watch if video else None,
        )
    result.participant = str(chosen.participant)
    result.extra["placements"] = policy_name if not file_poses else str(placements)
    written = _outputs(kept, recorder, image, video)
    result.extra["files"] = written
    if as_json:
        print_json({**result.to_json(), "skipped_scenes": _skipped(ds)})
    else:
        if result.error is None:  # a failed (service) episode: no empty table, only its one-line error below
            console.print(_episode_table(result))
        for f in written:
            console.print(f"wrote {f}")
    if result.error is not None:
        from packseq.errors import PackseqError

        raise PackseqError(f"episode {result.name} failed: {result.error}")


def _outputs(kept: list[Any], recorder: list[Any], image: Path | None, video: Path | None) -> list[str]:
    written = []
    if kept and image is not None:
        from packseq.sim.render import save_image

        save_image(kept[0], image, "perspective")
        top = image.with_name(f"{image.stem}-top{image.suffix}")
        save_image(kept[0], top, "top")
        written += [str(image), str(top)]
    if recorder and video is not None:
        from packseq.sim.render import save_video

        rec = recorder[0]
        rec()
        rec.close()
        save_video(rec.frames, video)
        written.append(str(video))
    return written


def _episode_table(result: Any) -> Any:
    from packseq.cli._output import Table

    j = result.to_json()
    title = f"sim {j['name']} ({j['method']}): " + (
        f"failed: {j['error']}" if j["error"] else ("success" if j["success"] else "not a success")
    )
    table = Table(title=title)
    for col in ("#", "object", "inside", "settled", "moved (cm)", "turned (deg)", "load (kg)", "crushed", "pose"):
        table.add_column(col, justify="left" if col in ("object", "pose") else "right")
    for o in j["objects"]:
        load = f"{o['max_load_kg']:.2f}" if o["fragility"] else "-"
        table.add_row(
            str(o["step"] + 1),
            o["object"],
            "yes" if o["inside"] else "NO",
            "yes" if o["settled"] else "no",
            f"{100 * o['displacement_m']:.1f}",
            f"{o['rotation_deg']:.0f}",
            load,
            "YES" if o["crushed"] else "",
            o["source"],
        )
    fill = j["fill_ratio"]
    table.caption = (
        f"{j['inside']}/{j['n_objects']} inside; fill {fill if fill is None else round(fill, 2)} box heights; "
        f"compactness {j['compactness']}; sim {j['sim_time_s']} s, CPU {j['cpu_time_s']} s, wall {j['wall_time_s']} s"
    )
    return table


# --- sim replay -----------------------------------------------------------------------------------------


@sim_app.command("replay")
def replay_command(
    dataset: Path = _DATASET,
    scenes: str | None = typer.Option(None, "--scenes", help="Comma-separated scene names (default: every scene)."),
    jobs: int = _JOBS,
    snap: float = _SNAP,
    meshes: Path | None = _MESHES,
    skip_invalid: bool = _SKIP,
    as_json: bool = _JSON,
    show_progress: bool = _PROGRESS,
) -> None:
    """Replay the people's own orders and poses; the success rate says whether the simulator agrees with them."""
    import time

    from packseq.cli._output import console, print_json
    from packseq.sim.runner import Job, compare_table, recorded

    _sim()
    ds = _open(dataset, skip_invalid)
    chosen = _select(ds, scenes)
    _check_meshes(meshes, chosen)
    geometries = _geometries([s for s in ds if s.placements])
    work = [
        Job(s.name, "human", tuple(p.object for p in s.placements), str(s.participant), recorded(s), snap)
        for s in chosen
    ]
    start = time.perf_counter()
    results = _progress_run(work, geometries, None, jobs, show_progress, "replaying", meshes=meshes)
    wall = time.perf_counter() - start
    table = compare_table(results)
    doc = {
        "scenes": len(results),
        "jobs": jobs,
        "snap_m": snap,
        "wall_s": round(wall, 2),
        "summary": table.get("human", {}),
        "episodes": [r.to_json() for r in results],
        "skipped_scenes": _skipped(ds),
    }
    if as_json:
        print_json(doc)
        return
    console.print(_compare_rich({"replay": table.get("human", {})}, "replay: the people's orders and poses"))
    failed = [r for r in results if r.error]
    for r in failed:
        console.print(f"{r.name}: failed: {r.error}")
    console.print(f"{len(results)} scenes in {wall:.1f} s wall with --jobs {jobs}")


# --- sim compare ----------------------------------------------------------------------------------------


@sim_app.command("compare")
def compare_command(
    dataset: Path = _DATASET,
    methods: str = typer.Option(
        DEFAULT_METHODS,
        "--methods",
        help="Comma-separated orders to pack the scenes in: human, heavy-first, planning methods, METHOD-sample.",
    ),
    placements: str = _PLACEMENTS,
    model: Path | None = _MODEL,
    scenes: str | None = typer.Option(None, "--scenes", help="Comma-separated scene names (default: every scene)."),
    jobs: int = _JOBS,
    seed: int = typer.Option(
        0,
        "--seed",
        help="Seed of the bootstrap, and of random and sampled orders (each scene's mixed with its name).",
        callback=v.integer(0),
    ),
    figure: Path | None = typer.Option(
        None, "--figure", help="Write a figure of the table (PNG, SVG, PDF).", callback=v.output_file()
    ),
    meshes: Path | None = _MESHES,
    skip_invalid: bool = _SKIP,
    as_json: bool = _JSON,
    show_progress: bool = _PROGRESS,
) -> None:
    """Pack every scene in each method's order (same placement policy): success, stability, crushing, space."""
    import time

    from packseq.cli._output import console, print_json
    from packseq.sim.runner import Job, check_method, compare_table, order_for, scene_seed

    _sim()
    names = list(dict.fromkeys(m.strip().lower() for m in methods.split(",") if m.strip()))
    if not names:
        raise InputError("--methods: expected comma-separated method names such as human,beam-3")
    _check_suffix("--figure", figure, FIGURE_SUFFIXES)
    ds = _open(dataset, skip_invalid)
    chosen = _select(ds, scenes)
    _check_meshes(meshes, chosen)
    the_model = _model(model)
    families = sorted(getattr(the_model, "families", None) or {})
    skipped: dict[str, str] = {}
    usable = []
    for name in names:
        try:
            usable.append(check_method(name, families))
        except InputError as exc:
            skipped[name] = str(exc)
    usable = list(dict.fromkeys(usable))
    if not usable:
        raise InputError(f"--methods: none of {', '.join(names)} can be run ({'; '.join(skipped.values())})")
    policy, policy_name = _policy(placements, ds, the_model)
    geometries = {**_geometries([s for s in ds if s.placements]), **getattr(policy, "geometries_", {})}
    work = []
    for name in usable:
        for s in chosen:
            objects = [p.object for p in s.placements]
            try:
                order = order_for(name, objects, the_model, seed=scene_seed(seed, s.name))
            except InputError as exc:
                skipped[name] = str(exc)
                break
            work.append(Job(s.name, name, tuple(order), str(s.participant)))
    usable = [n for n in usable if n not in skipped]
    work = [j for j in work if j.method in usable]
    start = time.perf_counter()
    results = _progress_run(work, geometries, policy, jobs, show_progress, "simulating", meshes=meshes)
    wall = time.perf_counter() - start
    table = compare_table(results, seed=seed)
    table = {m: table[m] for m in usable if m in table}
    errors = [{"scene": r.name, "method": r.method, "error": r.error} for r in results if r.error]
    if figure is not None:
        _figure(table, figure)
    doc = {
        "scenes": len(chosen),
        "model": str(model) if model is not None else "packaged",
        "placements": policy_name,
        "seed": seed,
        "jobs": jobs,
        "wall_s": round(wall, 2),
        "methods": table,
        "skipped": skipped,
        "errors": errors,
        "skipped_scenes": _skipped(ds),
    }
    if as_json:
        print_json(doc)
        return
    for name, why in skipped.items():
        print(f"skipped {name}: {why}", file=sys.stderr)
    console.print(_compare_rich(table, f"sim compare: {len(chosen)} scenes, poses from {policy_name}"))
    for e in errors:
        console.print(f"{e['scene']} ({e['method']}): failed: {e['error']}", markup=False, highlight=False)
    console.print(f"{len(results)} episodes in {wall:.1f} s wall with --jobs {jobs}")
    if figure is not None:
        console.print(f"wrote {figure}")


def _cell(m: dict[str, Any], pct: bool = False, digits: int = 2) -> str:
    if m.get("mean") is None:
        return "-"
    lo, hi = m["ci95"]
    if pct:
        return f"{m['mean']:.0%} [{lo:.0%}, {hi:.0%}]"
    return f"{m['mean']:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _compare_rich(table: dict[str, dict[str, Any]], title: str) -> Any:
    from packseq.cli._output import Table

    t = Table(title=title, caption="mean [95% participant-session bootstrap interval]")
    cols = ("method", "success", "inside", "moved (cm)", "crushed", "fill (box h)", "compactness", "n", "errors")
    for col in cols:
        t.add_column(col, justify="left" if col == "method" else "right")
    for name, row in table.items():
        if not row:
            continue
        t.add_row(
            name,
            _cell(row["success"], True),
            _cell(row["inside"], True),
            _cell(row["displacement_cm"], digits=1),
            _cell(row["crushed"]),
            _cell(row["fill"]),
            _cell(row["compactness"]),
            str(row["episodes"]),
            str(row["errors"]),
        )
    return t


def _figure(table: dict[str, dict[str, Any]], path: Path) -> None:
    from packseq._extras import require
    from packseq.cli._validate import atomic_output

    require("plots", "matplotlib", feature="sim compare --figure")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [
        ("success", "success rate"),
        ("displacement_cm", "mean displacement (cm)"),
        ("crushed", "crushed"),
        ("fill", "fill height / box height"),
        ("compactness", "compactness"),
    ]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.0 * len(panels), 3.2), constrained_layout=True)
    names = list(table)
    for ax, (key, label) in zip(axes, panels, strict=True):
        means = [table[n][key]["mean"] if table[n][key]["mean"] is not None else float("nan") for n in names]
        lo = [
            m - (table[n][key]["ci95"][0] if table[n][key]["ci95"][0] is not None else m)
            for n, m in zip(names, means, strict=True)
        ]
        hi = [
            (table[n][key]["ci95"][1] if table[n][key]["ci95"][1] is not None else m) - m
            for n, m in zip(names, means, strict=True)
        ]
        ax.bar(range(len(names)), means, yerr=[lo, hi], color="#4C72B0", capsize=3)
        ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=8)
        ax.set_title(label, fontsize=9)
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lower().lstrip("."), dpi=120)
    plt.close(fig)


def register(app: typer.Typer) -> None:
    """Add this module's commands to the root app."""
    app.add_typer(sim_app, name="sim")
