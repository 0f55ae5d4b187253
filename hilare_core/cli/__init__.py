"""The `hilare` command. Each subcommand lives in its own module with a `register(subparsers)`;
installed packages add theirs under the entry point group ``hilare.subcommands`` (the web app
adds `serve`)."""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from hilare_core import __version__
from hilare_core.errors import InputError

# Subcommand modules of this package, in the order `hilare --help` lists them.
SUBCOMMANDS = (
    "simulate",
    "montecarlo",
    "compare",
    "evaluate",
    "presets",
    "plan",
    "tune",
    "text",
    "svg",
)


class UsageError(Exception):
    """A command line that argparse rejected."""


class OneLineParser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage, so errors stay one line."""

    def error(self, message: str) -> NoReturn:  # noqa: D102 - argparse hook
        raise UsageError(f"{self.prog}: {message}")


# A subcommand's `register(subparsers)`: adds its parser, with `handler` set in its defaults.
Register = Callable[[argparse._SubParsersAction], None]


def build_parser(extra_subcommands: Sequence[Register] = ()) -> argparse.ArgumentParser:
    """The parser with every core subcommand plus `extra_subcommands` (register functions)."""
    parser = OneLineParser(prog="hilare", description="Hilare robot waypoint navigation.")
    parser.add_argument("--version", action="version", version=f"hilare {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for name in SUBCOMMANDS:
        importlib.import_module(f"hilare_core.cli.{name}").register(subparsers)
    for register in extra_subcommands:
        register(subparsers)
    return parser


def run(argv: Sequence[str] | None, extra_subcommands: Sequence[Register] = ()) -> int:
    """Parse argv and run the subcommand; bad input gives exit code 2 and one line on stderr."""
    parser = build_parser(extra_subcommands)
    try:
        args = parser.parse_args(argv)
        return int(args.handler(args) or 0)
    except (UsageError, InputError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def installed_subcommands() -> list[Register]:
    """The `register` functions of the ``hilare.subcommands`` entry points, by name (the first
    one of a name on sys.path wins)."""
    points: dict[str, importlib.metadata.EntryPoint] = {}
    for point in importlib.metadata.entry_points(group="hilare.subcommands"):
        points.setdefault(point.name, point)
    return [points[name].load() for name in sorted(points)]


def main(argv: Sequence[str] | None = None) -> None:
    """Console-script entry point: the core subcommands and the installed ones. A reader that
    goes away (`hilare presets so | head`) ends the command quietly with 141 (128 + SIGPIPE,
    what a shell shows for a tool stopped that way)."""
    try:
        code = run(argv, extra_subcommands=installed_subcommands())
        sys.stdout.flush()
    except BrokenPipeError:
        # Point stdout at /dev/null so that the interpreter's own flush at exit is quiet too.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 141
    sys.exit(code)
