"""The console-script entry point: answers a cached ``packseq data stats --json`` before loading the CLI.

Importing typer, rich, numpy and scipy takes longer than answering from the cache, so this module
recognises exactly ``data stats DATASET --json [--skip-invalid]`` (flags in any order), checks the memo
under the dataset's fingerprint (see :mod:`packseq.data.cache`) and prints the stored answer. Anything
else, or any miss, goes to :func:`packseq.cli.main.run` unchanged.
"""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["cached_stats", "run"]


_FLAGS = {"--json", "--skip-invalid"}


def cached_stats(argv: list[str]) -> bytes | None:
    """The JSON output of a ``data stats --json`` call when the memo has it, else ``None``."""
    if len(argv) < 4 or argv[:2] != ["data", "stats"] or "--json" not in argv:
        return None
    rest = argv[2:]
    positional = [a for a in rest if not a.startswith("-")]
    if len(positional) != 1 or any(a.startswith("-") and a not in _FLAGS for a in rest):
        return None
    from packseq.data import cache

    if cache.disabled_by_env():
        return None
    root = Path(positional[0])
    options = "skip" if "--skip-invalid" in rest else "strict"  # as packseq.cli.data.stats_memo_options
    return cache.memo_get("stats-json", root, options, cache.dataset_fingerprint(root))


def run() -> None:
    """Console-script entry point."""
    out = cached_stats(sys.argv[1:])
    if out is None:
        from packseq.cli.main import run as full

        full()
        return
    sys.stdout.buffer.write(out)
    sys.stdout.buffer.flush()


if __name__ == "__main__":
    run()
