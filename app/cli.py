"""The installed `hilare` command: the core subcommands plus `hilare serve`."""

from __future__ import annotations

from collections.abc import Sequence

from hilare_core.cli import main as core_main


def main(argv: Sequence[str] | None = None) -> None:
    """Console-script entry point."""
    core_main(argv, extra_subcommands=("app.serve_cli",))
