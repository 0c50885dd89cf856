"""``packseq``: the entry point. Sub-commands live one group per module in this package.

This is the only module that turns errors into exit codes: a :class:`~packseq.errors.PackseqError` becomes
one line on stderr and exit code 1; anything unexpected becomes one line and exit code 2 (set
``PACKSEQ_DEBUG=1`` to see the traceback). Usage errors are reported by typer itself (exit code 2).
"""

from __future__ import annotations

import os
import sys
import warnings

import typer

from packseq import __version__
from packseq.cli import data, evaluate, model, plan, plot, serve, sim, stats, study, train, view
from packseq.errors import PackseqError

__all__ = ["app", "main", "run"]

app = typer.Typer(
    name="packseq",
    help="Learn the order in which people pack groceries into a box, and predict it.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)
"""The ``packseq`` command: every verb registers itself on it (``register(app)`` in each module)."""


def _version(value: bool) -> None:
    if value:
        print(f"packseq {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version."),
) -> None:
    """Learn the order in which people pack groceries into a box, and predict it."""


for _module in (data, train, plan, model, serve, evaluate, stats, study, plot, view, sim):
    _module.register(app)


def main(argv: list[str] | None = None) -> int:
    """Run the CLI and return its exit code; never lets a traceback reach the user."""
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        try:
            result = app(args=argv, prog_name="packseq", standalone_mode=False)
        except typer.Exit as exc:
            return exc.exit_code
        except typer.Abort:
            print("aborted", file=sys.stderr)
            return 130
        except typer.TyperException as exc:  # usage and parameter errors, as one line
            if type(exc).__name__ == "NoArgsIsHelpError":  # the help was printed: that is the answer
                return 0
            print(f"error: {_usage_message(exc)}", file=sys.stderr)
            return int(getattr(exc, "exit_code", 2))
        except SystemExit as exc:
            if exc.code is None:
                return 0
            return exc.code if isinstance(exc.code, int) else 1
        except PackseqError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print("interrupted", file=sys.stderr)
            return 130
        except BrokenPipeError:
            return 0
        except Exception as exc:  # the CLI never prints a traceback
            if os.environ.get("PACKSEQ_DEBUG"):
                raise
            print(f"internal error: {type(exc).__name__}: {exc} (PACKSEQ_DEBUG=1 shows details)", file=sys.stderr)
            return 2
    return result if isinstance(result, int) else 0


def _usage_message(exc: Exception) -> str:
    """Click's message on one line, with the command to ask for help."""
    format_message = getattr(exc, "format_message", None)
    message = format_message() if callable(format_message) else str(exc)
    message = " ".join(message.split())
    ctx = getattr(exc, "ctx", None)
    command = getattr(ctx, "command_path", None) or "packseq"
    return f"{message} (see '{command} --help')"


def _show_warning(message: Warning | str, category: type[Warning], *_: object, **__: object) -> None:
    """Warnings as one line on stderr, without Python's file and source line."""
    print(f"warning: {message}", file=sys.stderr)


def run() -> None:
    """Console-script entry point."""
    sys.exit(main())


if __name__ == "__main__":
    run()
