"""Fixtures of the core tests."""

import pytest

from hilare_core.cli import run


@pytest.fixture
def cli(capsys):
    """Run `hilare ARGV...` in this process; returns (exit code, stdout, stderr)."""

    def run_cli(*argv: str) -> tuple[int, str, str]:
        code = run(list(argv))
        out, err = capsys.readouterr()
        return code, out, err

    return run_cli
