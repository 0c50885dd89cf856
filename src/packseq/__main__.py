"""``python -m packseq``: the same as the ``packseq`` command."""

from packseq.cli.fast import run

run()
