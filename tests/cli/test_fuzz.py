"""Every command refuses bad input with one line (issue 18).

The harness walks the click tree of ``packseq.cli.main.app`` and, for every command and every parameter,
feeds bad values by the parameter's kind (number, probability, output path, input path, ...) into an
otherwise valid command line. Each case must exit 1 or 2 with exactly one ``error:`` line on stderr that names
the option or the value, no ``internal error``, no traceback, within 10 s, leaving no new file behind.

Cases run in-process but in a forked child of the test process (the heavy imports are done once, before
forking), two at a time, so a hang is killed after 10 s instead of hanging the suite. All selected cases
run once per session in the ``results`` fixture; each parametrized test then checks its own result.
"""

from __future__ import annotations

import io
import os
import pickle
import shutil
import signal
import socket
import sys
import time
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import typer

from packseq.cli.main import app

TIMEOUT_S = 10.0
# Base command lines whose valid work alone takes seconds (placement cross-validation, physics): a longer budget, so a
# bad output found only when writing (/dev/full) is told apart from a hang on a loaded machine.
TIMEOUTS_S = {
    "evaluate --placements": 40.0,
    "evaluate --turing": 40.0,
    "plot turing": 40.0,
    "sim run": 40.0,
    "sim replay": 40.0,
    "sim compare": 40.0,
}
PARALLEL = max(1, min(2, os.cpu_count() or 1))

NUMBERS = ("nan", "inf", "-inf", "-1", "0", "1e30", str(2**63), str(-(2**63) - 1))
PROBABILITIES = ("2", "-0.1", "nan")
OUTPUTS = ("DIR", "UNDER_FILE", "PROC", "DEVFULL")  # resolved per case by _resolve
INPUT_FILES = ("MISSING", "DIR", "FIFO", "/dev/zero", "LOOP")
INPUT_DIRS = ("MISSING", "FILE", "FIFO", "/dev/zero", "LOOP", "EMPTY_DIR")
PROPORTIONS = ("nan/5", "5/inf", "-1/5", "6/5", "1/0", "5/1e30", f"1/{10**30}", f"{2**63}/{2**63}", "3/1000000000000")
VOLUMES = ("0.9:0.7", "0:0.5", "0.5:2", "nan:0.9", "0.7", "a:b")
RANGES = ("0:1:0", "nan:0.1:0.01", "0:inf:0.1", "0:1:1e-30", "0.1:0.05:0.01", "a:b:c")

# A valid command line per command, as {parameter name: value}; the parameter under test is replaced.
# Paths are relative to the case's working folder (see _workspace).
BASE: dict[str, dict[str, object]] = {
    "data stats": {"dataset": "ds"},
    "data export": {"dataset": "ds", "output": "out.csv"},
    "data check": {"dataset": "ds"},
    "data placements": {"dataset": "ds"},
    "train": {"source": "ds", "output": "out.json", "families": "none"},
    "train --preset": {"source": "ds", "output": "out.json", "families": "none", "preset": "thesis"},
    "predict": {"objects": ["banana", "cracker box"]},
    "plan": {"objects": ["banana", "cracker box"]},
    "model import-legacy": {"pickle_file": "legacy.pkl", "output": "out.json"},
    "model info": {"model": "model.json"},
    "model diff": {"a": "model.json", "b": "model.json", "sets": "5"},
    "serve": {"port": "BUSY_PORT"},
    "evaluate": {"dataset": "ds", "methods": "random", "folds": "2", "progress": False},
    "evaluate --model": {"dataset": "ds", "model": "model.json", "methods": "random", "progress": False},
    "evaluate --placements": {"dataset": "ds", "folds": "2", "progress": False, "placements": True},
    "evaluate --turing": {"dataset": "ds", "methods": "position", "folds": "2", "progress": False, "turing": True},
    "plot turing": {"source": "ds", "output": "out.png", "methods": "position", "folds": "2"},
    "stats compare": {"first": "15/17", "second": "8/16"},
    "stats power": {"p1": "0.88", "p2": "0.5"},
    "study create": {"db": "new.db", "scenes": "ds", "trials": "4", "conditions": "real,random", "model": "model.json"},
    "study create --object-sets": {
        "db": "new.db",
        "scenes": "ds",
        "trials": "4",
        "conditions": "real,random",
        "object_sets": "random",
        "volume": "0.7:0.9",
    },
    "study next": {"db": "study.db"},
    "study answer": {"db": "study.db", "trial": "2", "judgement": "human"},
    "study release": {"db": "study.db", "trial": "1"},
    "study status": {"db": "study.db"},
    "study report": {"db": "study.db"},
    "study export": {"db": "study.db", "output": "out.csv"},
    "plot durations": {"dataset": "ds", "output": "out.png"},
    "plot placements": {"dataset": "ds", "output": "out.png", "objects": "banana"},
    "plot orientations": {"dataset": "ds", "output": "out.png", "objects": "banana"},
    "plot sweep": {"source": "ds", "output": "out.png", "thresholds": "0.05:0.1:0.05"},
    "plot chain": {"model": "model.json", "output": "out.dot"},
    "plot placement": {"dataset": "ds", "scene": "p1_s1", "output": "out.png"},
    "plot placement-errors": {"source": "ds", "output": "out.png", "folds": "2"},
    "plot levels": {"model": "model.json", "obj": "<start>", "output": "out.png"},
    "plot study": {"db": "study.db", "output": "out.png"},
    "report": {"dataset": "ds", "output": "out.html"},
    "view": {"dataset": "ds", "scene": "p1_s1", "save": "out.rrd", "no_plan": True},
    "sim run": {"dataset": "ds", "scene": "p1_s1"},
    "sim replay": {"dataset": "ds", "scenes": "p1_s1", "show_progress": False},
    "sim compare": {"dataset": "ds", "methods": "human", "scenes": "p1_s1", "show_progress": False},
}
# Base command lines that are a variant of a command (another mode of it): walked like a command of their own.
VARIANTS = {name: name.split(" --")[0] for name in BASE if " --" in name}

# Paths: which parameter is an output, a file read, or a folder read (folder or sequence file for "source").
OUTPUT_PARAMS = {"output", "report", "session_db", "save", "image", "video", "figure"}
INPUT_FILE_PARAMS = {"model", "pickle_file", "attributes", "study", "db", "batch"}
INPUT_DIR_PARAMS = {"dataset", "scenes", "source", "train", "test", "meshes"}
# Parameters that are probabilities, alphas or support thresholds: also get PROBABILITIES.
PROBABILITY_PARAMS = {"alpha", "min_probability", "min_support", "chosen", "target", "p1", "p2"}
SPECIAL = {"first": PROPORTIONS, "second": PROPORTIONS, "thresholds": RANGES, "sweep": RANGES, "volume": VOLUMES}
INPUT_OVERRIDES = {  # study create makes its database: an output; model diff's A and B are model files
    ("study create", "db"): "output",
    ("model diff", "a"): "input_file",
    ("model diff", "b"): "input_file",
}

# (command, parameter, value) that are valid and must succeed: the harness is honest about what it accepts.
ALLOWED: dict[tuple[str, str, str], str] = {
    ("plan", "max_length", "0"): "0 = no length limit (Beam-N)",
    ("predict", "max_length", "0"): "0 = no length limit (Beam-N)",
    ("plan", "seed", "0"): "seed 0 is a seed",
    ("predict", "seed", "0"): "seed 0 is a seed",
    ("study create", "seed", "0"): "seed 0 is a seed",
    ("study create --object-sets", "seed", "0"): "seed 0 is a seed",
    ("evaluate", "seed", "0"): "seed 0 is a seed",
    ("evaluate --model", "seed", "0"): "seed 0 is a seed",
    ("plot chain", "min_probability", "0"): "0 keeps every edge",
    ("plot chain", "min_support", "0"): "0 keeps every transition",
    ("plot chain", "top_k", "0"): "0 draws every transition",
    ("train", "min_support", "0"): "0 keeps every transition",
    ("evaluate", "min_support", "0"): "0 keeps every transition",
    ("stats power", "p1", "0"): "a proportion of 0 is a proportion",
    ("stats power", "p2", "0"): "a proportion of 0 is a proportion",
    ("train --preset", "min_support", "0"): "0 keeps every transition",
    ("train", "family_sample", "0"): "0 skips the families (duckdb/spark)",
    ("train", "family_max_objects", "0"): "0 = no object limit for the families",
    ("train --preset", "family_sample", "0"): "0 skips the families (duckdb/spark)",
    ("train --preset", "family_max_objects", "0"): "0 = no object limit for the families",
    ("evaluate --placements", "seed", "0"): "seed 0 is a seed",
    ("evaluate --turing", "seed", "0"): "seed 0 is a seed",
    ("evaluate --turing", "min_support", "0"): "0 keeps every transition",
    ("model diff", "sets", "0"): "no random object sets: the transitions are still compared",
    ("train", "min_direction_ratio", "1e30"): "a huge ratio keeps only one-way transitions",
    ("train", "min_direction_ratio", str(2**63)): "a huge ratio keeps only one-way transitions",
    ("train --preset", "min_direction_ratio", "1e30"): "a huge ratio keeps only one-way transitions",
    ("train --preset", "min_direction_ratio", str(2**63)): "a huge ratio keeps only one-way transitions",
    ("model diff", "seed", "0"): "seed 0 is a seed",
    ("sim run", "seed", "0"): "seed 0 is a seed",
    ("sim compare", "seed", "0"): "seed 0 is a seed",
    ("sim run", "snap", "0"): "0 drops a recorded pose straight down (the default)",
    ("sim replay", "snap", "0"): "0 drops a recorded pose straight down (the default)",
}
# Valid values whose command does its whole (slow) work: not run, so the suite stays within its time budget.
VALID_BUT_SLOW = {
    ("plot sweep", "chosen", "0"): "threshold 0 is on the axis; drawing the sweep takes seconds",
    ("report", "min_support", "0"): "0 keeps every transition; the report draws every figure",
    ("report", "sim", "0"): "0 = no simulation section (the default); the report draws every figure",
    ("plot levels", "per_level", "0"): "0 draws every state of each level (tests/plots/test_plots_levels.py)",
}


@dataclass(frozen=True)
class Case:
    command: str
    param: str
    value: str
    kind: str
    also: tuple[tuple[str, str], ...] = ()  # other parameters changed from the base, for an issue's exact case
    variant: str = ""  # a key of VARIANTS: the base command line used instead of the command's own

    @property
    def base(self) -> str:
        return self.variant or self.command

    @property
    def id(self) -> str:
        extra = "".join(f",{name}={value}" for name, value in self.also)
        return f"{self.base}:{self.param}={self.value}{extra}"


def _leaves(group: Any, prefix: tuple[str, ...] = ()) -> list[tuple[str, Any]]:
    """Every leaf command of the click tree (typer ships its own click: duck-typed, not isinstance)."""
    if hasattr(group, "commands"):
        found: list[tuple[str, Any]] = []
        for name, sub in sorted(group.commands.items()):
            found += _leaves(sub, (*prefix, name))
        return found
    return [(" ".join(prefix), group)]


COMMANDS = dict(_leaves(typer.main.get_command(app)))


def _kind(command: str, param: Any) -> str | None:
    name = param.name or ""
    if (command, name) in INPUT_OVERRIDES:
        return INPUT_OVERRIDES[(command, name)]
    if name in SPECIAL:
        return "special"
    if name in OUTPUT_PARAMS:
        return "output"
    if name in INPUT_DIR_PARAMS:
        return "input_dir"
    if name in INPUT_FILE_PARAMS:
        return "input_file"
    if _annotation(param) in (int, float):
        return "probability" if name in PROBABILITY_PARAMS else "number"
    return None  # flags, choices and free text: nothing typed to fuzz


def _annotation(param: Any) -> object:
    """The parameter's Python type, without ``| None``."""
    annotation = param.type_descriptor.annotation
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    return args[0] if len(args) == 1 else annotation


def _values(command: str, param: Any, kind: str) -> tuple[str, ...]:
    if kind == "special":
        return SPECIAL[param.name or ""]
    if kind == "output":
        return OUTPUTS
    if kind == "input_dir":
        return INPUT_DIRS
    if kind == "input_file":
        return INPUT_FILES
    if kind == "probability":
        return tuple(dict.fromkeys(NUMBERS + PROBABILITIES))
    return NUMBERS


def _cases() -> list[Case]:
    cases = []
    for command in COMMANDS:
        assert command in BASE, f"no valid base command line for {command!r}: add one to BASE"
    for base in BASE:
        command = VARIANTS.get(base, base)
        assert command in COMMANDS, f"BASE names {base!r}, which is no command"
        for param in COMMANDS[command].params:
            kind = _kind(command, param)
            if kind is None:
                continue
            for value in _values(command, param, kind):
                cases.append(Case(command, param.name or "", value, kind, variant=base if base != command else ""))
    return cases


CASES = _cases()

# The cases issue 18 lists, by id: each must be among CASES (checked by test_issue_cases_are_covered).
ISSUE_CASES = (
    "stats compare:first=3/1000000000000",
    "stats power:p2=0.5000001,p1=0.5",
    "study create:trials=1e30",
    "plan:beam_width=1e30",
    "predict:beam_width=1e30",
    "plan:temperature=inf",
    "predict:temperature=inf",
    "plan:seed=1e30",
    "predict:seed=1e30",
    "study report:alpha=2",
    "study report:alpha=nan",
    "plot sweep:chosen=5",
    "plot chain:min_probability=2",
    "train:attributes=MISSING",
    "data export:output=DIR",
    "data export:output=PROC",
    "data export:output=DEVFULL",
    "study export:output=DIR",
    "study export:output=UNDER_FILE",
    "study export:output=PROC",
    "study export:output=DEVFULL",
    "study create:db=PROC",
    "study create:db=UNDER_FILE",
    f"stats compare:first=1/{10**30}",
    "study create:lease=nan",
    "study create:seed=1e30",
    "study next:lease=nan",
    "study next:lease=1e300",
    f"study answer:trial={2**63}",
    f"study answer:trial={-(2**63) - 1}",
    "study answer:trial=1e30",
    f"study release:trial={2**63}",
    f"study release:trial={-(2**63) - 1}",
    "study release:trial=1e30",
    "serve:log_level=bogus",
    "serve:session_db=DIR",
    "serve:session_db=UNDER_FILE",
    "serve:session_db=NOT_SQLITE",
    "serve:study=DIR",
    "serve:study=NOT_SQLITE",
)
_EXTRA = {  # issue cases outside the by-type values above
    ("study create", "trials", "1e30"),
    ("plan", "beam_width", "1e30"),
    ("predict", "beam_width", "1e30"),
    ("plot sweep", "chosen", "5"),
    ("study next", "lease", "1e300"),
    ("serve", "log_level", "bogus"),
    ("serve", "session_db", "NOT_SQLITE"),
    ("serve", "study", "NOT_SQLITE"),
}
_known = {c.id for c in CASES}
for _command, _param, _value in sorted(_EXTRA):
    if f"{_command}:{_param}={_value}" not in _known:
        CASES.append(Case(_command, _param, _value, "extra"))
CASES.append(Case("stats power", "p2", "0.5000001", "extra", (("p1", "0.5"),)))  # an effect near zero


# --- the fixtures every case works on ------------------------------------------------------------------


@pytest.fixture(scope="session")
def shared(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A synthetic dataset, a model, a study (trial 1 handed out), a legacy pickle and a busy port."""
    from packseq.markov.thesis_pickle import dumps_tables  # noqa: F401  (the pickle format lives there)
    from packseq.study import StudyStore
    from tests.fixtures.study_support import make_dataset, make_model, make_study

    root = tmp_path_factory.mktemp("fuzz-shared")
    ds = make_dataset(root / "ds")
    model = make_model(ds, root / "model.json")
    make_study(root / "study.db", ds, model, conditions="real,random", trials=4)
    StudyStore(root / "study.db").next_trial("P1")
    (root / "legacy.pkl").write_bytes(pickle.dumps(_legacy_tables(), protocol=4))
    return root


def _legacy_tables() -> list:
    from packseq.catalogue import CATALOGUE

    tables: list = [[] for _ in range(len(CATALOGUE.keys) + 1)]
    tables[0] = [[(2, 0.25), (17, 0.75)]]
    return tables


def _workspace(root: Path, shared: Path) -> Path:
    """The case's folder: links to the read-only inputs, a copy of the study database, odd files."""
    root.mkdir(parents=True)
    for name in ("ds", "model.json", "legacy.pkl"):
        (root / name).symlink_to(shared / name)
    shutil.copy(shared / "study.db", root / "study.db")
    (root / "afile").write_text("a regular file\n")
    (root / "not-sqlite.db").write_text("this is not a SQLite database\n")
    (root / "empty-dir").mkdir()
    os.mkfifo(root / "fifo")
    (root / "loop").symlink_to(root / "loop2")
    (root / "loop2").symlink_to(root / "loop")
    return root


def _resolve(value: str, base_value: object, ws: Path) -> str:
    """Placeholders to paths in the case's folder, keeping the base value's extension."""
    suffix = Path(str(base_value)).suffix if isinstance(base_value, str) else ""
    if value == "DIR":
        path = ws / f"a-dir{suffix}"
        path.mkdir(exist_ok=True)
        return str(path)
    simple = {
        "UNDER_FILE": str(ws / "afile" / f"x{suffix}"),
        "PROC": f"/proc/packseq-fuzz/x{suffix}",
        "DEVFULL": "/dev/full",
        "MISSING": str(ws / f"missing{suffix}"),
        "FILE": str(ws / "afile"),
        "FIFO": str(ws / "fifo"),
        "LOOP": str(ws / "loop"),
        "EMPTY_DIR": str(ws / "empty-dir"),
        "NOT_SQLITE": str(ws / "not-sqlite.db"),
    }
    return simple.get(value, value)


def _argv(case: Case, ws: Path, busy_port: int) -> tuple[list[str], str]:
    """The command line for a case, and the bad value as it appears in it."""
    cmd = COMMANDS[case.command]
    values: dict[str, object] = {**BASE[case.base], **dict(case.also)}
    shown = _resolve(case.value, values.get(case.param, "x.db" if case.param in ("study", "session_db") else ""), ws)
    values[case.param] = shown
    argv = case.command.split()
    positional: list[str] = []
    for param in cmd.params:
        if param.name not in values:
            continue
        value = values[param.name]
        value = str(busy_port) if value == "BUSY_PORT" else value
        if param.param_type_name == "argument":
            positional += value if isinstance(value, list) else [str(value)]
        else:
            if isinstance(value, bool):
                flag = param.opts[0] if value else (param.secondary_opts or [None])[0]
                if flag:
                    argv.append(flag)
            else:
                argv += [param.opts[0], str(value)]
    return [*argv, "--", *positional], shown


# --- running cases: forked children, two at a time, each killed after TIMEOUT_S ---------------------------


@dataclass
class Result:
    code: int | None  # None: killed after TIMEOUT_S
    stdout: str
    stderr: str
    seconds: float
    new_files: list[str]
    argv: list[str]
    shown: str


def _preload() -> None:
    """Import what the commands import lazily, once, so each forked child starts warm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot
    import pandas  # noqa: F401
    import scipy.stats  # noqa: F401
    import statsmodels.stats.power
    import statsmodels.stats.proportion  # noqa: F401
    import uvicorn  # noqa: F401

    import packseq.data
    import packseq.evaluation
    import packseq.modelfile
    import packseq.plots.chain
    import packseq.server.app
    import packseq.study
    import packseq.training  # noqa: F401


def _child(argv: list[str], ws: Path, out: Path, err: Path) -> None:
    """In the forked child: run the CLI in ``ws`` with stdout/stderr to files, then exit with its code."""
    code = 3
    try:
        os.setpgid(0, 0)
        os.chdir(ws)
        devnull = os.open(os.devnull, os.O_RDONLY)
        os.dup2(devnull, 0)
        os.dup2(os.open(out, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), 1)
        os.dup2(os.open(err, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), 2)
        sys.stdin = io.TextIOWrapper(io.FileIO(0, "r", closefd=False))
        sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), write_through=True)
        sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), write_through=True)
        os.environ.pop("PACKSEQ_DEBUG", None)
        from packseq.cli.main import main

        code = main(argv)
        sys.stdout.flush()
        sys.stderr.flush()
    except BaseException as exc:
        try:
            os.write(2, f"escaped main(): {type(exc).__name__}: {exc}\n".encode())
        finally:
            code = 4
    finally:
        os._exit(code if isinstance(code, int) else 5)


def _snapshot(ws: Path) -> set[str]:
    found = set()
    for folder, dirs, files in os.walk(ws):
        found.update(os.path.relpath(os.path.join(folder, name), ws) for name in dirs + files)
    return found


def run_cases(cases: list[Case], shared: Path, scratch: Path, busy_port: int) -> dict[str, Result]:
    _preload()
    pending = list(cases)
    running: dict[int, tuple[Case, float, Path, list[str], str, set[str]]] = {}
    results: dict[str, Result] = {}
    for n, case in enumerate(pending):
        ws = _workspace(scratch / f"case{n}" / "ws", shared)
        argv, shown = _argv(case, ws, busy_port)
        before = _snapshot(ws)
        while len(running) >= PARALLEL:
            _reap(running, results, block=True)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            _child(argv, ws, ws.parent / "stdout", ws.parent / "stderr")
        running[pid] = (case, time.monotonic(), ws, argv, shown, before)
    while running:
        _reap(running, results, block=True)
    return results


def _reap(running: dict, results: dict[str, Result], *, block: bool) -> None:
    while True:
        for pid, (case, started, ws, argv, shown, before) in list(running.items()):
            done, status = os.waitpid(pid, os.WNOHANG)
            elapsed = time.monotonic() - started
            code: int | None
            if done:
                code = os.waitstatus_to_exitcode(status)
            elif elapsed > TIMEOUTS_S.get(case.base, TIMEOUT_S):
                os.killpg(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                code = None
            else:
                continue
            del running[pid]
            new = sorted(_snapshot(ws) - before)
            results[case.id] = Result(
                code=code,
                stdout=(ws.parent / "stdout").read_text(errors="replace"),
                stderr=(ws.parent / "stderr").read_text(errors="replace"),
                seconds=elapsed,
                new_files=new,
                argv=argv,
                shown=shown,
            )
            shutil.rmtree(ws.parent, ignore_errors=True)
            return
        if not block:
            return
        time.sleep(0.01)


@pytest.fixture(scope="session")
def busy_port() -> object:
    """A port held open, so a valid ``serve`` stops at "cannot listen" instead of serving."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen()
        yield sock.getsockname()[1]


@pytest.fixture(scope="session")
def results(request: pytest.FixtureRequest, shared: Path, busy_port: int, tmp_path_factory) -> dict[str, Result]:
    """Run every selected case of this module once, in parallel forked children."""
    selected = [
        item.callspec.params["case"]
        for item in request.session.items
        if hasattr(item, "callspec") and isinstance(item.callspec.params.get("case"), Case)
    ]
    return run_cases(selected, shared, tmp_path_factory.mktemp("fuzz-cases"), busy_port)


def _param(case: Case) -> object:
    marks = []
    slow = VALID_BUT_SLOW.get((case.base, case.param, case.value))
    if slow:
        marks.append(pytest.mark.skip(reason=f"valid: {slow}"))
    return pytest.param(case, id=case.id, marks=marks)


def _names(case: Case) -> list[str]:
    """What an error about this case may name: the option's flags, the argument's name, the value."""
    param = next(p for p in COMMANDS[case.command].params if p.name == case.param)
    names = [*getattr(param, "opts", []), case.param, case.param.upper(), case.param.replace("_", "-")]
    if getattr(param, "metavar", None):
        names.append(param.metavar)
    return names


@pytest.mark.parametrize("case", [_param(c) for c in CASES])
def test_bad_value_is_refused_with_one_line(case: Case, results: dict[str, Result]) -> None:
    result = results[case.id]
    command_line = "packseq " + " ".join(result.argv)
    assert result.code is not None, f"{command_line}: still running after {TIMEOUTS_S.get(case.base, TIMEOUT_S):g} s"
    assert "Traceback" not in result.stderr, f"{command_line}: {result.stderr}"
    assert "internal error" not in result.stderr, f"{command_line}: {result.stderr.strip()}"
    key = (case.base, case.param, case.value)
    if key in ALLOWED:
        expected = 1 if case.command == "serve" else 0
        assert result.code == expected, f"{command_line} is valid ({ALLOWED[key]}): {result.stderr.strip()}"
        return
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert result.code in (1, 2), f"{command_line}: accepted (exit {result.code}); stderr {result.stderr!r}"
    assert len(errors) == 1, f"{command_line}: expected one error line, got {result.stderr!r}"
    assert not any(line.startswith("packseq serving") for line in result.stderr.splitlines()), command_line
    names = [*_names(case), result.shown, case.value]
    assert any(name and name in errors[0] for name in names), f"{command_line}: error names neither: {errors[0]}"
    assert not result.new_files, f"{command_line}: left {result.new_files} behind"


def test_issue_cases_are_covered() -> None:
    ids = {c.id for c in CASES}
    assert len(set(ISSUE_CASES)) == len(ISSUE_CASES) and not set(ISSUE_CASES) - ids, sorted(set(ISSUE_CASES) - ids)


def test_every_command_has_cases() -> None:
    commands = {c.command for c in CASES}
    assert commands == set(COMMANDS), sorted(set(COMMANDS) - commands)
