"""Update-rate (sigma) bounds and sigma sources for the adaptive laws.

The adaptive term (eq. 4, eq. 10) is ``rho_k = rho_{k-1} + sigma_k gamma c_{k-1} / B``;
its update rate ``sigma`` is limited for stability. A *sigma source* gives
``sigma_k`` from the force error ``e_f = f_e - f_d`` [N] each sample: a constant
(IO-AIC, FO-AIC) or the fuzzy system of section 3.3.2 (:mod:`fuzzy_foaic.control.fuzzy`).
The bounds and the sources take floats (one world) or arrays of one value per world (a batch).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from . import lanes


def sigma_bound_io(mass: float, damping: float, period_s: float) -> float:
    """IO-AIC bound ``0 < sigma < b T / (m + b T)`` (Jung 2004, Duan 2018).

    Args are ``m`` [N s^2/m], ``b`` [N s/m], ``T`` [s].
    """
    _check_mbt(mass, damping, period_s)
    return damping * period_s / (mass + damping * period_s)


def sigma_bound_eq38(mass: float, damping: float, period_s: float, beta: float, gamma: float = 1.0) -> float:
    """The paper's eq. (38): ``0 < sigma < b T gamma beta (1 - beta) / ((1 - beta) m + b T)``.

    Derived for the effective IOA law of eq. (9)-(10) with ``gamma = k_p``.
    Note: redoing eq. (33)-(37) with the factor ``gamma beta (1 - beta)`` kept on
    the sigma term gives ``b T / ((1 - beta) m + b T)`` instead; eq. (38) is that
    value times ``gamma beta (1 - beta)`` (see :func:`sigma_bound_eq38_rederived`).
    """
    _check_mbt(mass, damping, period_s)
    lanes.check_range("beta", beta, 0.0, 1.0)
    lanes.check_range("gamma", gamma, 0.0)
    return damping * period_s * gamma * beta * (1.0 - beta) / ((1.0 - beta) * mass + damping * period_s)


def sigma_bound_eq38_rederived(mass: float, damping: float, period_s: float, beta: float) -> float:
    """Eq. (33)-(37) redone keeping ``gamma beta (1 - beta)`` on the sigma term:
    ``b T / ((1 - beta) m + b T)``, i.e. the IO-AIC bound of the effective law
    ``(M, B) = (m / (gamma beta), b / (gamma beta (1 - beta)))``. Same approximations as the paper."""
    _check_mbt(mass, damping, period_s)
    lanes.check_range("beta", beta, 0.0, 1.0)
    return damping * period_s / ((1.0 - beta) * mass + damping * period_s)


def _check_mbt(mass: float, damping: float, period_s: float) -> None:
    lanes.check_range("mass", mass, 0.0)
    lanes.check_range("damping", damping, 0.0)
    lanes.check_range("period_s", period_s, 0.0)


class SigmaSource(ABC):
    """Gives the update rate ``sigma_k`` (dimensionless) from the force error."""

    @abstractmethod
    def sigma(self, e_f: float) -> float:
        """Take ``e_f = f_e - f_d`` [N] at this sample; return ``sigma_k``."""

    @abstractmethod
    def reset(self) -> None:
        """Forget any history."""

    lanes: int | None = None
    """``None`` for one world; for a batch (its numbers given as arrays), the number of worlds."""

    def structure(self) -> tuple:
        """What worlds sharing a batch must have in common (a hashable key)."""
        return (type(self),)


class ConstantSigma(SigmaSource):
    """A fixed update rate (IO-AIC, FO-AIC)."""

    def __init__(self, value: float) -> None:
        lanes.check_range("sigma", value, 0.0, lo_open=False)
        self.lanes = lanes.count(value)
        self.value = value if self.lanes is not None else float(value)

    def sigma(self, e_f: float) -> float:
        return self.value

    def reset(self) -> None:
        pass
