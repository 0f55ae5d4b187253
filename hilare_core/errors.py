"""The one error type for bad input: it names the field and the rule it broke."""

from __future__ import annotations


class InputError(ValueError):
    """Bad input: ``field`` names what was wrong, ``rule`` says what it must be."""

    def __init__(self, field: str, rule: str) -> None:
        super().__init__(f"{field}: {rule}")
        self.field = field
        self.rule = rule


def require_finite(field: str, value: object) -> float:
    """Return ``value`` (a number or a numeric string) as a float, or raise if it is not a
    finite number."""
    try:
        number = float(value)  # type: ignore[arg-type]  # anything float() takes
    except (TypeError, ValueError):
        raise InputError(field, f"must be a number, got {value!r}") from None
    if number != number or number in (float("inf"), float("-inf")):
        raise InputError(field, f"must be finite, got {value!r}")
    return number


def require(condition: bool, field: str, rule: str) -> None:
    """Raise ``InputError(field, rule)`` unless ``condition`` holds."""
    if not condition:
        raise InputError(field, rule)


def require_within(ranges: dict[str, tuple[float, float]], values: object) -> None:
    """Raise unless each attribute of `values` named in `ranges` lies in its [low, high]."""
    for name, (low, high) in ranges.items():
        value = getattr(values, name)
        require(low <= value <= high, name, f"must be between {low:g} and {high:g}, got {value:g}")
