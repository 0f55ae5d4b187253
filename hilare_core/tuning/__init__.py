"""Tuning the controller with multi-objective optimisation (paper §3, Table 2, Fig. 6).

`run_tuning` runs MOPSO (Coello Coello, Pulido & Lechuga 2004), or pymoo's NSGA2 or MOPSO_CD,
over `TuningProblem`, which scores a whole population at once with the batched simulator;
`pick_point` chooses a parameter set from the front.
"""

from hilare_core.tuning.front import compare_to_front, knee_point, pick_point, preference
from hilare_core.tuning.mopso import MOPSO
from hilare_core.tuning.problem import (
    DEFAULT_BOUNDS,
    TUNED_FIELDS,
    UNREACHED_PENALTY,
    VELOCITY_METRICS,
    TuningProblem,
)
from hilare_core.tuning.runner import (
    ALGORITHMS,
    TuningProgress,
    TuningResult,
    evaluate_params,
    run_tuning,
    validate_tuning,
)

__all__ = [
    "ALGORITHMS",
    "DEFAULT_BOUNDS",
    "MOPSO",
    "TUNED_FIELDS",
    "UNREACHED_PENALTY",
    "VELOCITY_METRICS",
    "TuningProblem",
    "TuningProgress",
    "TuningResult",
    "compare_to_front",
    "evaluate_params",
    "knee_point",
    "pick_point",
    "preference",
    "run_tuning",
    "validate_tuning",
]
