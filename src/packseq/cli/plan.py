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

_BATCH_KEYS = ("objects", "method", "beam_width", "max_length", "seed", "temperature")


def _planner_options(
    method: str | None, beam_width: int, max_length: int, seed: int | None, temperature: float
) -> dict:
    """Planner options from the command line, checked here so errors name the options as typed (--beam-width)."""
    from packseq.errors import InputError

    if beam_width < 1:
        raise InputError(f"--beam-width must be a positive integer, got {beam_width}")
    if max_length < 0:
        raise InputError(f"--max-length must be 0 (no limit) or a positive integer, got {max_length}")
    if seed is not None and seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {seed}")
    if not temperature > 0:
        raise InputError(f"--temperature must be a positive number, got {temperature:g}")
    return {
        "method": method,
        "beam_width": beam_width,
        "max_length": max_length or None,
        "seed": seed,
        "temperature": temperature,
    }


class _Planners:
    """Planners by option set, so a batch of thousands of lines builds each only once."""

    def __init__(self, model: Any, defaults: dict[str, Any]) -> None:
        self.model = model
        self.defaults = defaults
        self._cache: dict[tuple, Any] = {}

    def get(self, overrides: dict[str, Any]) -> Any:
        from packseq.planning.planner import Planner

        options = {**self.defaults, **overrides}
        key = tuple(sorted(options.items()))
        planner = self._cache.get(key)
        if planner is None:
            planner = Planner(self.model, **options)
            if len(self._cache) < 256:
                self._cache[key] = planner
        return planner


def _open_batch(batch: str) -> BinaryIO:
    from packseq.errors import InputError

    if batch == "-":
        return sys.stdin.buffer
    try:
        return open(batch, "rb")
    except OSError as exc:
        raise InputError(f"--batch {batch}: cannot open ({exc.strerror or exc})") from None


def _parse_line(raw: bytes, lineno: int) -> tuple[list[str], dict[str, Any]]:
    import orjson

    from packseq.errors import InputError

    try:
        request = orjson.loads(raw)
    except orjson.JSONDecodeError as exc:
        raise InputError(f"not valid JSON ({exc})") from None
    if not isinstance(request, dict):
        raise InputError('expected a JSON object such as {"objects": ["cracker box", "banana"]}')
    unknown = sorted(set(request) - set(_BATCH_KEYS))
    if unknown:
        raise InputError(f"unknown key(s) {', '.join(unknown)}; expected {', '.join(_BATCH_KEYS)}")
    objects = request.pop("objects", None)
    if not isinstance(objects, list) or not all(isinstance(o, str) for o in objects):
        raise InputError('"objects" must be a list of object names')
    if "max_length" in request and request["max_length"] == 0:
        request["max_length"] = None
    return objects, request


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
                objects, overrides = _parse_line(raw, lineno)
                planner = planners.get(overrides)
                if kind == "predict":
                    result: dict[str, Any] = {"line": lineno, "sequence": planner.predict(objects)}
                else:
                    result = {"line": lineno, **planner.plan(objects).to_dict()}
            except (PackseqError, TypeError) as exc:
                failed += 1
                result = {"line": lineno, "error": f"line {lineno}: {exc}"}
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
    method: str,
    beam_width: int,
    max_length: int,
    seed: int | None,
    temperature: float,
    batch: str | None,
    as_json: bool,
) -> None:
    from packseq.cli._output import console, err_console, print_json
    from packseq.errors import InputError
    from packseq.modelfile import load_model

    options = _planner_options(method, beam_width, max_length, seed, temperature)
    model = load_model(model_path)
    if method is not None and method not in model.methods:
        raise InputError(f"--method must be one of {', '.join(model.methods)}, got {method!r}")
    planners = _Planners(model, options)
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
    planner = planners.get({})
    if kind == "predict":
        sequence = planner.predict(objects)
        if as_json:
            print_json({"sequence": sequence})
            return
        _print_sequence(console, sequence, len(objects))
        return
    result = planner.plan(objects)
    if as_json:
        print_json(result.to_dict())
        return
    _print_plan(console, result)


def _print_sequence(console: Any, sequence: list[str], given: int) -> None:
    for i, name in enumerate(sequence, start=1):
        console.print(f"{i:>3}. {name}")
    if len(sequence) < given:
        console.print(f"[dim]({given - len(sequence)} of {given} objects not in this prediction; see `packseq plan`)")


def _print_plan(console: Any, result: Any) -> None:
    from rich.table import Table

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
_METHOD_HELP = (
    "attributes (the default when the model has it), beam, beam-3, beam-n, greedy, random, sample, or another "
    "model family stored in the model file (position, precedence, plackett-luce, vmm)."
)
_MAXLEN_HELP = "Longest chunk (3 = Beam-3, as in the thesis); 0 = no limit (Beam-N)."
_BATCH_HELP = (
    'JSON lines {"objects": [...], options...} from FILE (- for stdin); one JSON line out per request, with its '
    'input "line" number (blank lines skipped). See docs/planning.md.'
)


Objects = Annotated[list[str] | None, typer.Argument(help="Objects to pack (copies allowed).")]
ModelOption = Annotated[Path | None, typer.Option("--model", "-m", help=_MODEL_HELP)]
MethodOption = Annotated[str | None, typer.Option("--method", help=_METHOD_HELP)]
BeamWidthOption = Annotated[int, typer.Option("--beam-width", help="Beams kept by beam search.")]
MaxLengthOption = Annotated[int, typer.Option("--max-length", help=_MAXLEN_HELP)]
SeedOption = Annotated[int | None, typer.Option("--seed", help="Seed for random and sample.")]
TemperatureOption = Annotated[float, typer.Option("--temperature", help="Temperature for sample.")]
BatchOption = Annotated[str | None, typer.Option("--batch", metavar="FILE", help=_BATCH_HELP)]


def predict_command(
    objects: Objects = None,
    model: ModelOption = None,
    method: MethodOption = None,
    beam_width: BeamWidthOption = 5,
    max_length: MaxLengthOption = 3,
    seed: SeedOption = None,
    temperature: TemperatureOption = 1.0,
    batch: BatchOption = None,
    as_json: Annotated[bool, typer.Option("--json", help='Print JSON: {"sequence": [...]}.')] = False,
) -> None:
    """One prediction from <start>: the next chunk to pack (may hold fewer objects than given)."""
    _common("predict", objects, model, method, beam_width, max_length, seed, temperature, batch, as_json)


def plan_command(
    objects: Objects = None,
    model: ModelOption = None,
    method: MethodOption = None,
    beam_width: BeamWidthOption = 5,
    max_length: MaxLengthOption = 3,
    seed: SeedOption = None,
    temperature: TemperatureOption = 1.0,
    batch: BatchOption = None,
    as_json: Annotated[bool, typer.Option("--json", help='Print JSON: {"plan", "chunks", "unreachable"}.')] = False,
) -> None:
    """The whole episode: chunk after chunk from <start> until every object is ordered."""
    _common("plan", objects, model, method, beam_width, max_length, seed, temperature, batch, as_json)


def register(app: typer.Typer) -> None:
    """Add ``predict`` and ``plan`` to the root app."""
    app.command("predict")(predict_command)
    app.command("plan")(plan_command)
