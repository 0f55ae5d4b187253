"""Argument helpers shared by the subcommands."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hilare_core.errors import InputError, require, require_finite


def print_json(document) -> None:
    """One JSON object on stdout."""
    sys.stdout.write(json.dumps(document) + "\n")


def parse_set_options(options: list[str]) -> dict[str, float]:
    """`NAME=VALUE` strings as a dict of floats."""
    result = {}
    for option in options:
        name, sep, value = option.partition("=")
        require(bool(sep) and bool(name), "--set", f"expects NAME=VALUE, got {option!r}")
        result[name.strip()] = require_finite(name.strip(), value)
    return result


def load_params_file(path: str) -> dict[str, float]:
    """Parameter fields from a JSON file: `{"params": {name: value}}` or a flat `{name: value}`."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError("--params", f"cannot read {path} ({exc.__class__.__name__})") from None
    except json.JSONDecodeError as exc:
        raise InputError("--params", f"{path} is not valid JSON ({exc.msg})") from None
    if isinstance(data, dict) and isinstance(data.get("params"), dict):
        data = data["params"]
    require(isinstance(data, dict), "--params", f"{path} must hold a JSON object of parameters")
    return {str(k): require_finite(str(k), v) for k, v in data.items()}
