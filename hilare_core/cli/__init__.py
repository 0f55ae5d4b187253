"""The `hilare` command. Each subcommand lives in its own module with a `register(subparsers)`."""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from hilare_core import __version__
from hilare_core.errors import InputError

# Subcommand modules of this package, in the order `hilare --help` lists them.
SUBCOMMANDS = ("simulate", "presets", "plan", "tune", "compare")


class UsageError(Exception):
    """A command line that argparse rejected."""


class OneLineParser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage, so errors stay one line."""

    def error(self, message: str) -> None:  # noqa: D102 - argparse hook
        raise UsageError(f"{self.prog}: {message}")


def build_parser(extra_subcommands: Sequence[str] = ()) -> argparse.ArgumentParser:
    """The parser with every core subcommand plus `extra_subcommands` (dotted module names)."""
    parser = OneLineParser(prog="hilare", description="Hilare robot waypoint navigation.")
    parser.add_argument("--version", action="version", version=f"hilare {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for name in SUBCOMMANDS:
        importlib.import_module(f"hilare_core.cli.{name}").register(subparsers)
    for module in extra_subcommands:
        importlib.import_module(module).register(subparsers)
    return parser


def run(argv: Sequence[str] | None, extra_subcommands: Sequence[str] = ()) -> int:
    """Parse argv and run the subcommand; bad input gives exit code 2 and one line on stderr."""
    parser = build_parser(extra_subcommands)
    try:
        args = parser.parse_args(argv)
        return int(args.handler(args) or 0)
    except (UsageError, InputError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def main(argv: Sequence[str] | None = None) -> None:
    """Console-script entry point."""
    sys.exit(run(argv))
