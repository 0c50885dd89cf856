"""The command line: ``packseq`` (see :mod:`packseq.cli.main`)."""

__all__ = []
