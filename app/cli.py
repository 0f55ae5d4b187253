"""The installed `hilare` command: the core subcommands plus `hilare serve`."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from hilare_core.cli import run


def main(argv: Sequence[str] | None = None) -> None:
    """Console-script entry point."""
    sys.exit(run(argv, extra_subcommands=("app.serve_cli",)))
