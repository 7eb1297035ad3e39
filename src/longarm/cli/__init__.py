"""The ``longarm`` command line: argparse, one thin function per subcommand, errors -> one line."""

from longarm.cli.main import main

__all__ = ["main"]
