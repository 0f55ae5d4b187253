"""A disturbance profile and a seed as the web app takes them (REST bodies, the scene's panel).

Over the network a profile is a name of `hilare_core.disturbance.PROFILES` or an object of its
fields, never a file path (the server would read its own files); the fields must be JSON
numbers. Every bad input is an `InputError` naming the field (`disturbance.slip_sigma: ...`).
"""

from __future__ import annotations

from collections.abc import Mapping

from hilare_core.disturbance import PROFILES, DisturbanceProfile, get_disturbance
from hilare_core.errors import require

FIELD = "disturbance"


def resolve_disturbance(spec: DisturbanceProfile | str | Mapping | None) -> DisturbanceProfile:
    """The profile of a name (None: `ideal`), of {field: number}, or the profile itself;
    InputError otherwise."""
    if isinstance(spec, DisturbanceProfile):
        return spec
    if spec is None or isinstance(spec, str):
        name = "ideal" if spec is None else spec
        require(
            name in PROFILES,
            FIELD,
            f"unknown profile {name!r}; profiles: {', '.join(PROFILES)}, or an object of fields",
        )
        return PROFILES[name]
    require(isinstance(spec, Mapping), FIELD, "must be a profile name or an object of fields")
    for name, value in spec.items():
        require(
            isinstance(value, (int, float)) and not isinstance(value, bool),
            f"{FIELD}.{name}",
            f"must be a number, got {value!r}",
        )
    return get_disturbance(dict(spec), FIELD)


def profile_name(profile: DisturbanceProfile) -> str | None:
    """The name of PROFILES that is this profile, or None for a custom one."""
    return next((name for name, known in PROFILES.items() if known == profile), None)
