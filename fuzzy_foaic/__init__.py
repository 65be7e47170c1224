"""fuzzy_foaic: a reproducible benchmark of robotic contact-force controllers.

Implements the fuzzy fractional-order adaptive impedance controller
(Fuzzy-FO-AIC) and the five laws it is compared with, as interchangeable
outer-loop strategies (:mod:`fuzzy_foaic.control`).
"""

__version__ = "0.1.0"

__all__ = ["PolicyStrategy", "__version__"]


def __getattr__(name: str):
    # imported on first use: the command line holds its stop signals while its modules load
    # (fuzzy_foaic._entry), and importing the package must not load numpy before that
    if name == "PolicyStrategy":  # a learned policy as a strategy
        from .control.policy import PolicyStrategy

        return PolicyStrategy
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
