"""``packseq predict`` and ``packseq plan``: one chunk, or the whole episode, for the objects on the table.

packseq plan "cracker box" banana "tomato soup can" strawberry bread --json
packseq predict --batch requests.jsonl > predictions.jsonl
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, BinaryIO

import typer
from rich.markup import escape

__all__ = ["plan_command", "predict_command", "register"]

from packseq.planning.options import PlanOptions, method_help

_CLI_OPTIONS = ("method", "beam_width", "max_length", "seed", "sample", "temperature")
"""The PlanOptions fields predict and plan take as flags (stack detection needs a session: not here)."""


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _as_typed(message: str, names: tuple[str, ...], spell: Any = _flag) -> str:
    """A PlanOptions error with the field name spelled as the user typed it (``--beam-width``)."""
    for name in names:
        if message.startswith(f"{name} "):
            return spell(name) + message[len(name) :]
    return message




def _planner_options(
    method: str | None, beam_width: int, max_length: int, seed: int | None, temperature: float | None, sample: bool
) -> PlanOptions:
    """PlanOptions from the command line; errors name the option as typed (--beam-width)."""
    from packseq.errors import InputError

    try:
        return PlanOptions(
            method=method,
            beam_width=beam_width,
            max_length=max_length,
            seed=seed,
            temperature=temperature,
            sample=sample,
        )
    except InputError as exc:
        raise InputError(_as_typed(str(exc), _CLI_OPTIONS)) from None


class _Planners:
    """Planners by option set, so a batch of thousands of lines builds each only once."""

    def __init__(self, model: Any, defaults: PlanOptions) -> None:
        self.model = model
        self.defaults = defaults
        self._cache: dict[PlanOptions, Any] = {}

    def get(self, options: PlanOptions | None = None) -> Any:
        from packseq.planning.planner import Planner

        options = options or self.defaults
        planner = self._cache.get(options)
        if planner is None:
            planner = Planner(self.model, options)
            if len(self._cache) < 256:
                self._cache[options] = planner
        return planner


def _open_batch(batch: str) -> BinaryIO:
    from packseq.errors import InputError

    if batch == "-":
        return sys.stdin.buffer
    try:
        return open(batch, "rb")
    except OSError as exc:
        raise InputError(f"--batch {batch}: cannot open ({exc.strerror or exc})") from None


def _parse_line(raw: bytes, lineno: int, defaults: PlanOptions) -> tuple[list[str], PlanOptions]:
    """Objects and options of one batch line: its keys override the command line's options."""
    import orjson

    from packseq.errors import InputError

    try:
        request = orjson.loads(raw)
    except orjson.JSONDecodeError as exc:
        raise InputError(f"not valid JSON ({exc})") from None
    if not isinstance(request, dict):
        raise InputError('expected a JSON object such as {"objects": ["cracker box", "banana"]}')
    objects = request.pop("objects", None)
    unknown = sorted(set(request) - set(_CLI_OPTIONS))
    if unknown:
        raise InputError(f"unknown key(s) {', '.join(unknown)}; expected objects, {', '.join(_CLI_OPTIONS)}")
    if not isinstance(objects, list) or not all(isinstance(o, str) for o in objects):
        raise InputError('"objects" must be a list of object names')
    if not request:
        return objects, defaults
    return objects, PlanOptions.from_mapping({**defaults.to_dict(), **request}, where=f"line {lineno}")


def _batch_lines(handle: BinaryIO) -> Iterator[tuple[int, bytes]]:
    """Non-blank lines with their physical (1-based) line number, so output lines name the input line."""
    for lineno, raw in enumerate(handle, start=1):
        if raw.strip():
            yield lineno, raw


def _run_batch(batch: str, planners: _Planners, kind: str) -> int:
    """JSON lines in, JSON lines out (same order, each with its input ``line``); a bad line gives an error line."""
    import orjson

    from packseq.errors import PackseqError

    out = sys.stdout.buffer
    failed = 0
    handle = _open_batch(batch)
    try:
        for lineno, raw in _batch_lines(handle):
            try:
                objects, options = _parse_line(raw, lineno, planners.defaults)
                planner = planners.get(options)
                if kind == "predict":
                    result: dict[str, Any] = {"line": lineno, "sequence": planner.predict(objects)}
                else:
                    result = {"line": lineno, **planner.plan(objects).to_dict()}
            except (PackseqError, TypeError) as exc:
                failed += 1
                message = str(exc)
                if not message.startswith(f"line {lineno}: "):
                    message = f"line {lineno}: {message}"
                result = {"line": lineno, "error": message}
            out.write(orjson.dumps(result) + b"\n")
            out.flush()
    finally:
        if handle is not sys.stdin.buffer:
            handle.close()
    return failed


def _common(
    kind: str,
    objects: list[str] | None,
    model_path: Path | None,
    method: str | None,
    beam_width: int,
    max_length: int,
    seed: int | None,
    temperature: float | None,
    batch: str | None,
    as_json: bool,
    placements: bool = False,
    sample: bool = False,
) -> None:
    from packseq.cli._output import console, err_console, print_json
    from packseq.errors import InputError
    from packseq.modelfile import load_model
    from packseq.planning.options import get_method

    options = _planner_options(method, beam_width, max_length, seed, temperature, sample)
    model = load_model(model_path)
    if options.method is not None:
        try:
            get_method(options.method, model.families)
        except InputError as exc:
            raise InputError(f"--method: {exc}") from None
    planners = _Planners(model, options)
    if placements and model.placement is None:
        raise InputError(
            f"--placements: the model {model_path or '(default)'} has no placement section; "
            "train one with `packseq train BOXED_FOLDER -o model.json --placements` and pass --model"
        )
    if placements and batch is not None:
        raise InputError("--placements is not available with --batch")
    if batch is not None:
        if objects:
            raise InputError("give objects either as arguments or with --batch, not both")
        failed = _run_batch(batch, planners, kind)
        if failed:
            err_console.print(f"{failed} line(s) failed; see the error lines in the output")
            raise typer.Exit(1)
        return
    if not objects:
        raise InputError(f"{kind}: give at least one object (e.g. 'cracker box' banana), or --batch FILE")
    planner = planners.get()
    if kind == "predict":
        sequence = planner.predict(objects)
        if as_json:
            print_json({"sequence": sequence})
            return
        _print_sequence(console, sequence, len(objects))
        return
    result = planner.plan(objects)
    poses = _placements(model, result.plan) if placements else None
    if as_json:
        out = result.to_dict()
        if poses is not None:
            out["placements"] = poses
        print_json(out)
        return
    _print_plan(console, result)
    if poses is not None:
        _print_placements(console, poses)


def _placements(model: Any, plan: list[str]) -> list[dict[str, Any]]:
    from packseq.placement.sequence import place_sequence

    return [s.to_json() for s in place_sequence(model.placement, plan)]


def _print_placements(console: Any, poses: list[dict[str, Any]]) -> None:
    from rich.table import Table

    table = Table(title="where each object goes (box frame, m: x along the width, y up, z along the length)")
    for col in ("#", "object", "x", "y", "z", "face", "fill height"):
        table.add_column(col, justify="left" if col in ("object", "face") else "right")
    for i, p in enumerate(poses, start=1):
        x, y, z = p["position"]
        flag = "" if p["feasible"] else " [yellow](no room: lowest spot)[/yellow]"
        table.add_row(str(i), p["object"], f"{x:.3f}", f"{y:.3f}", f"{z:.3f}", p["face"] + flag, f"{p['height']:.3f}")
    console.print(table)


def _print_sequence(console: Any, sequence: list[str], given: int) -> None:
    for i, name in enumerate(sequence, start=1):
        console.print(f"{i:>3}. {escape(name)}")
    if len(sequence) < given:
        console.print(f"[dim]({given - len(sequence)} of {given} objects not in this prediction; see `packseq plan`)")


def _print_plan(console: Any, result: Any) -> None:
    from packseq.cli._output import Table

    table = Table(title="packing plan")
    table.add_column("#", justify="right")
    table.add_column("object")
    table.add_column("chunk", justify="right")
    unreachable = list(result.unreachable)
    position = 0
    for c, chunk in enumerate(result.chunks, start=1):
        for name in chunk:
            position += 1
            note = name
            if name in unreachable and position > len(result.plan) - len(result.unreachable):
                note = f"{name} [yellow](unreachable)[/yellow]"
            table.add_row(str(position), note, str(c))
    console.print(table)
    if result.unreachable:
        console.print(
            f"[yellow]{len(result.unreachable)} object(s) the chain cannot reach from <start>, placed last in the "
            f"given order:[/yellow] {', '.join(result.unreachable)}"
        )


_MODEL_HELP = "Model file (default: the model shipped with packseq, trained on BoxED)."
_BATCH_HELP = (
    'JSON lines {"objects": [...], options...} from FILE (- for stdin); one JSON line out per request, with its '
    'input "line" number (blank lines skipped). See docs/planning.md.'
)


def _option(name: str) -> Any:
    """A typer option for one PlanOptions field: its flag from the field name, its help from the field."""
    return typer.Option(_flag(name), help=PlanOptions.field_info(name)[1]["help"])


def _default(name: str) -> Any:
    return PlanOptions.field_info(name)[0]


Objects = Annotated[list[str] | None, typer.Argument(help="Objects to pack (copies allowed).")]
ModelOption = Annotated[Path | None, typer.Option("--model", "-m", help=_MODEL_HELP)]
MethodOption = Annotated[
    str | None,
    typer.Option(
        "--method",
        help=f"Default: attributes when the model has it, else beam; any case. {method_help()}; or any other "
        "order-model family stored in the model file.",
    ),
]
BeamWidthOption = Annotated[int, _option("beam_width")]
MaxLengthOption = Annotated[int, _option("max_length")]
SeedOption = Annotated[int | None, _option("seed")]
TemperatureOption = Annotated[float | None, _option("temperature")]
SampleOption = Annotated[bool, _option("sample")]
BatchOption = Annotated[str | None, typer.Option("--batch", metavar="FILE", help=_BATCH_HELP)]
_MAX_LENGTH_DEFAULT: int = _default("max_length") or 0


def predict_command(
    objects: Objects = None,
    model: ModelOption = None,
    method: MethodOption = _default("method"),
    beam_width: BeamWidthOption = _default("beam_width"),
    max_length: MaxLengthOption = _MAX_LENGTH_DEFAULT,
    seed: SeedOption = _default("seed"),
    temperature: TemperatureOption = _default("temperature"),
    sample: SampleOption = _default("sample"),
    batch: BatchOption = None,
    as_json: Annotated[bool, typer.Option("--json", help='Print JSON: {"sequence": [...]}.')] = False,
) -> None:
    """One prediction from <start>: the next chunk to pack (may hold fewer objects than given)."""
    _common("predict", objects, model, method, beam_width, max_length, seed, temperature, batch, as_json, False, sample)


def plan_command(
    objects: Objects = None,
    model: ModelOption = None,
    method: MethodOption = _default("method"),
    beam_width: BeamWidthOption = _default("beam_width"),
    max_length: MaxLengthOption = _MAX_LENGTH_DEFAULT,
    seed: SeedOption = _default("seed"),
    temperature: TemperatureOption = _default("temperature"),
    sample: SampleOption = _default("sample"),
    batch: BatchOption = None,
    as_json: Annotated[bool, typer.Option("--json", help='Print JSON: {"plan", "chunks", "unreachable"}.')] = False,
    placements: Annotated[
        bool, typer.Option("--placements", help="Also suggest each object's pose (needs a model with placements).")
    ] = False,
) -> None:
    """The whole episode: chunk after chunk from <start> until every object is ordered."""
    _common(
        "plan", objects, model, method, beam_width, max_length, seed, temperature, batch, as_json, placements, sample
    )


def register(app: typer.Typer) -> None:
    """Add ``predict`` and ``plan`` to the root app."""
    app.command("predict")(predict_command)
    app.command("plan")(plan_command)
