"""A short option letter means the same thing in every command (issue 12): ``-m`` is ``--model`` everywhere."""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import typer

from packseq.cli.main import app

EXPECTED = {"-m": "--model", "-o": "--output"}
"""Letters with a fixed meaning: any command that has the long option must also offer this letter for it."""


def _leaves(group: Any, prefix: tuple[str, ...] = ()) -> list[tuple[str, Any]]:
    if hasattr(group, "commands"):
        found: list[tuple[str, Any]] = []
        for name, sub in sorted(group.commands.items()):
            found += _leaves(sub, (*prefix, name))
        return found
    return [(" ".join(prefix), group)]


COMMANDS = _leaves(typer.main.get_command(app))


def _options(command: Any) -> list[tuple[list[str], list[str]]]:
    """(short, long) option strings of each option of a click command."""
    out = []
    for param in command.params:
        names = [*param.opts, *getattr(param, "secondary_opts", [])]
        if param.param_type_name == "option":
            out.append(([n for n in names if not n.startswith("--")], [n for n in names if n.startswith("--")]))
    return out


def test_the_tree_has_commands_and_short_options() -> None:
    assert len(COMMANDS) > 10
    assert any(short for _, command in COMMANDS for short, _ in _options(command))


def test_each_short_letter_maps_to_one_long_name_across_commands() -> None:
    meanings: dict[str, dict[str, list[str]]] = defaultdict(lambda: defaultdict(list))
    for name, command in COMMANDS:
        for shorts, longs in _options(command):
            for short in shorts:
                meanings[short][longs[0] if longs else "(none)"].append(name)
    clashes = {short: dict(by_long) for short, by_long in meanings.items() if len(by_long) > 1}
    assert not clashes, f"short options with different meanings across commands: {clashes}"


def test_fixed_letters_are_offered_wherever_their_long_option_exists() -> None:
    missing = [
        f"{name}: {long} has no {short}"
        for name, command in COMMANDS
        for shorts, longs in _options(command)
        for short, long in EXPECTED.items()
        if long in longs and short not in shorts
    ]
    assert not missing, "; ".join(missing)
