"""fuzzy_foaic: a reproducible benchmark of robotic contact-force controllers.

Implements the fuzzy fractional-order adaptive impedance controller
(Fuzzy-FO-AIC) and the five laws it is compared with, as interchangeable
outer-loop strategies (:mod:`fuzzy_foaic.control`). From Python:
``fuzzy_foaic.run("onedof-sine", "fuzzy-fo-aic", duration_s=2.0)`` and the other names of
``__all__`` (:mod:`fuzzy_foaic.api`).
"""

__version__ = "0.1.0"

_API = (
    "TRACE_UNITS",
    "ApiError",
    "EvaluationResult",
    "RunResult",
    "RunSet",
    "StudyResult",
    "TuningResult",
    "load_scenario",
    "register",
    "run",
    "run_evaluation",
    "run_many",
    "run_study",
    "run_tuning",
)
"""The Python API (:mod:`fuzzy_foaic.api`; ``docs/python.md``)."""

__all__ = ["PolicyStrategy", "__version__", *_API]


def __getattr__(name: str):
    # imported on first use: the command line holds its stop signals while its modules load
    # (fuzzy_foaic._entry), and importing the package must not load numpy before that
    if name == "PolicyStrategy":  # a learned policy as a strategy
        from .control.policy import PolicyStrategy

        return PolicyStrategy
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    """The module's names and the lazily imported public ones (for completion in a notebook)."""
    return sorted({*globals(), *__all__})
