"""Admittance forms: from a generalised force input ``w`` [N] to the offset ``u`` [m].

Convention (:mod:`fuzzy_foaic.control.interface`, ``docs/conventions.md``): ``u`` is the offset along
the surface normal ``n`` (positive = into the surface); the commanded position
is ``x_c = x_r + u``. Every form solves one linear law per sample,

    Z(u) = w,   w = gamma(c) + rho_gain * rho,

with ``c = f_d - f_e`` the force error and ``rho`` the adaptive term; the
strategy (:mod:`fuzzy_foaic.control.builtin_laws`) builds ``w``. ``rho_gain`` is the
damping that multiplies ``rho`` in the law (``b`` in eq. 3, ``b/(beta(1-beta))``
in eq. 9), which the adaptive law divides by (eq. 10).

Discretisation: implicit (backward) differences at period ``T`` with the input
of the current sample, ``u'_k = (u_k - u_{k-1}) / T``. For the integer-order
law this is exactly the Grunwald-Letnikov operator of order 2, so the
fractional forms reduce to it sample for sample at ``alpha = 2``.

Every numeric argument may be a float (one world) or an array of one value per world (a batch,
:mod:`~fuzzy_foaic.control.lanes`): the constructors compute the coefficients, and ``step``
advances the state, with the same operations for both.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from .._check import check_range
from . import lanes
from .fractional import FractionalOperator


class Admittance(ABC):
    """One linear admittance law, stepped once per outer-loop period."""

    rho_gain: float
    """Damping [N s/m] that multiplies ``rho`` in the law (eq. 3: ``b``; eq. 9: ``b / (beta (1 - beta))``)."""

    period_s: float

    lanes: int | None = None
    """``None`` for one world; for a batch (its numbers given as arrays), the number of worlds."""

    def structure(self) -> tuple:
        """What worlds sharing a batch must have in common (a hashable key)."""
        return (type(self),)

    @abstractmethod
    def step(self, w: float) -> float:
        """Advance one period with input ``w`` [N]; return the offset ``u_k`` [m]."""

    @abstractmethod
    def reset(self) -> None:
        """Return to rest: ``u = u' = 0`` and no history."""

    @property
    def gains(self) -> tuple[float, float]:
        """The target ``(m_d [N s^2/m], b_d [N s/m])`` in the constructor's terms (before any IOA transform)."""
        return self.mass, self.damping

    def set_gains(self, mass: float, damping: float) -> None:
        """Replace ``m_d`` [N s^2/m] and ``b_d`` [N s/m] (same meaning as the constructor's) for the next steps.

        The coefficients are recomputed; the history (past offsets) is kept, so a
        change mid-run continues from the current state: a variable impedance whose
        gains are held over each period. ``rho_gain`` follows the new damping.
        """
        lanes.check_range("mass", mass, 0.0, lo_open=False)
        lanes.check_range("damping", damping, 0.0)
        self._apply_gains(mass, damping)

    def _apply_gains(self, mass: float, damping: float) -> None:
        """Recompute the law's coefficients for checked gains."""
        raise NotImplementedError(f"{type(self).__name__} has no settable gains")


class MassDamperSpring(Admittance):
    """Integer-order impedance ``m u'' + b u' + k u = w`` (Hogan [7]).

    Backward differences: ``m (u_k - 2u_{k-1} + u_{k-2}) / T^2 + b (u_k - u_{k-1}) / T
    + k u_k = w_k``. ``m = 0`` gives a damper (first-order law).

    Args:
        mass: ``m`` [N s^2/m], ``>= 0``.
        damping: ``b`` [N s/m], ``> 0``.
        stiffness: ``k`` [N/m], ``>= 0``.
        period_s: ``T`` [s].
    """

    def __init__(self, mass: float, damping: float, stiffness: float, period_s: float) -> None:
        lanes.check_range("mass", mass, 0.0, lo_open=False)
        lanes.check_range("damping", damping, 0.0)
        lanes.check_range("stiffness", stiffness, 0.0, lo_open=False)
        check_range("period_s", period_s, 0.0)
        self.lanes = lanes.count(mass, damping, stiffness)
        self.stiffness, self.period_s = stiffness, period_s
        self._apply_gains(mass, damping)
        self.reset()

    def _apply_gains(self, mass: float, damping: float) -> None:
        self.mass, self.damping = mass, damping
        self.rho_gain = damping
        t = self.period_s
        self._c1 = 2.0 * mass / t**2 + damping / t  # coefficient of u_{k-1}
        self._c2 = -mass / t**2  # coefficient of u_{k-2}
        self._inv = 1.0 / (mass / t**2 + damping / t + self.stiffness)

    def step(self, w: float) -> float:
        u = (w + self._c1 * self._u1 + self._c2 * self._u2) * self._inv
        self._u2 = self._u1
        self._u1 = u
        return u

    def reset(self) -> None:
        self._u1 = lanes.zeros(self.lanes)
        self._u2 = lanes.zeros(self.lanes)


class FractionalMassDamperSpring(Admittance):
    """Fractional impedance ``m D^alpha u + b u' + k u = w`` (eq. 3 with ``k``; FO-IC with ``k > 0``).

    ``D^alpha`` is any :class:`~fuzzy_foaic.control.fractional.FractionalOperator`
    (Grunwald-Letnikov or Oustaloup); the implicit update is solved exactly
    using the operator's feedthrough: ``u_k = (w_k - m F_k + b u_{k-1} / T) /
    (m D + b / T + k)`` with ``D^alpha u_k = D u_k + F_k``.
    """

    def __init__(self, operator: FractionalOperator, mass: float, damping: float, stiffness: float) -> None:
        lanes.check_range("mass", mass, 0.0, lo_open=False)
        lanes.check_range("damping", damping, 0.0)
        lanes.check_range("stiffness", stiffness, 0.0, lo_open=False)
        self.lanes = lanes.joined("operator", lanes.count(mass, damping, stiffness), operator)
        self.operator = operator
        self.mass, self.damping, self.stiffness = mass, damping, stiffness
        self.period_s = operator.period_s
        self._apply_gains(mass, damping)
        self.reset()

    def _apply_gains(self, mass: float, damping: float) -> None:
        self.mass, self.damping = mass, damping
        self.rho_gain = damping
        self._b_t = damping / self.operator.period_s
        self._inv = 1.0 / (mass * self.operator.feedthrough + self._b_t + self.stiffness)

    def structure(self) -> tuple:
        return (type(self), self.operator.structure())

    def step(self, w: float) -> float:
        u = (w - self.mass * self.operator.free_response() + self._b_t * self._u1) * self._inv
        self.operator.step(u)
        self._u1 = u
        return u

    def reset(self) -> None:
        self.operator.reset()
        self._u1 = lanes.zeros(self.lanes)


class IOAParallel(Admittance):
    """The paper's integer-order approximation in its parallel form, eq. (6).

    ``Y(s) = beta / (m s^2 + b s + k) + (1 - beta) / (b s + k)``: the offset is
    ``u = beta u_IO + (1 - beta) u_damper``, both sub-admittances driven by the
    same input ``w = c + b rho``. ``beta = alpha - 1`` moves the law from a
    damper (``beta -> 0``) to the integer-order impedance (``beta -> 1``).
    """

    def __init__(self, mass: float, damping: float, stiffness: float, beta: float, period_s: float) -> None:
        lanes.check_range("beta", beta, 0.0, 1.0)
        self.lanes = n = lanes.count(mass, damping, stiffness, beta)
        self.beta = beta
        self.period_s = period_s
        mass, damping, stiffness = (lanes.spread(v, n) for v in (mass, damping, stiffness))
        self._io = MassDamperSpring(mass, damping, stiffness, period_s)
        self._damper = MassDamperSpring(0.0, damping, stiffness, period_s)
        self.rho_gain = damping

    @property
    def gains(self) -> tuple[float, float]:
        return self._io.gains

    def set_gains(self, mass: float, damping: float) -> None:
        """Both sub-admittances take the new ``b_d``; the integer-order one the new ``m_d``."""
        self._io.set_gains(mass, damping)
        self._damper.set_gains(0.0, damping)
        self.rho_gain = damping

    def step(self, w: float) -> float:
        return self.beta * self._io.step(w) + (1.0 - self.beta) * self._damper.step(w)

    def reset(self) -> None:
        self._io.reset()
        self._damper.reset()


class IOAEffective(MassDamperSpring):
    """The IOA in the effective form the paper analyses, eq. (7)-(9) (before the pre-PID).

    Eq. (7) inverts the parallel form as if ``1/(a + b) = 1/a + 1/b``, giving one
    integer-order law with effective mass ``m / beta`` and damping
    ``b / (beta (1 - beta))`` (and stiffness ``k / (beta (1 - beta))``):

        (m / beta) u'' + (b / (beta (1 - beta))) (u' - rho) + k / (beta (1 - beta)) u = gamma(c).

    Dividing by ``gamma = k_p`` gives eq. (9); the pre-PID lives in the strategy.
    Unlike :class:`IOAParallel` it does not reduce to the integer-order law as
    ``beta -> 1`` (the effective damping diverges).
    """

    def __init__(self, mass: float, damping: float, stiffness: float, beta: float, period_s: float) -> None:
        lanes.check_range("beta", beta, 0.0, 1.0)
        self.beta = beta
        self._nominal = (mass, damping)
        scale = 1.0 / (beta * (1.0 - beta))
        super().__init__(mass / beta, damping * scale, stiffness * scale, period_s)

    @property
    def gains(self) -> tuple[float, float]:
        """The nominal ``(m_d, b_d)``; the law uses ``m_d / beta`` and ``b_d / (beta (1 - beta))``."""
        return self._nominal

    def set_gains(self, mass: float, damping: float) -> None:
        """New nominal ``m_d``, ``b_d``: the law takes ``m_d / beta`` and ``b_d / (beta (1 - beta))`` (eq. 9)."""
        lanes.check_range("mass", mass, 0.0, lo_open=False)
        lanes.check_range("damping", damping, 0.0)
        self._nominal = (mass, damping)
        super()._apply_gains(mass / self.beta, damping * (1.0 / (self.beta * (1.0 - self.beta))))
