"""fuzzy_foaic: a reproducible benchmark of robotic contact-force controllers.

Implements the fuzzy fractional-order adaptive impedance controller
(Fuzzy-FO-AIC) and the five laws it is compared with, as interchangeable
outer-loop strategies (:mod:`fuzzy_foaic.control`).
"""

__version__ = "0.1.0"

from .control.policy import PolicyStrategy as PolicyStrategy  # noqa: E402  (a learned policy as a strategy)
