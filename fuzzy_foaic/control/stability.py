"""Stability of the sampled closed loop of the paper's Fig. 7, and the true sigma boundary.

Fig. 7: ideal position loop (the tip reaches the command one period later) and
a linear spring ``f_k = k_e u_{k-1}`` (bilateral, i.e. no loss of contact, the
small-signal model). The outer law is this project's discretisation of an
integer-order admittance (:class:`~fuzzy_foaic.control.admittance.MassDamperSpring`)
with a P pre-regulator ``gamma = k_p`` and the adaptive term of eq. (10):

    a u_k = c1 u_{k-1} + c2 u_{k-2} + k_p c_k + B rho_k,
    rho_k = rho_{k-1} + sigma k_p c_{k-1} / B,     c_k = f_d - k_e u_{k-1},

with ``a = M/T^2 + B/T + K``, ``c1 = 2M/T^2 + B/T``, ``c2 = -M/T^2``. It covers
IO-AIC (``M, B = m, b``, ``k_p = 1``) and the effective IOA law of eq. (9)-(10)
that eq. (38) is derived for (``M, B = m / beta, b / (beta (1 - beta))``,
``k_p = gamma``). With the state ``x_k = (u_k, u_{k-1}, rho_k)`` the loop is
``x_{k+1} = A x_k`` (plus the input ``f_d``); it is stable iff the spectral
radius of ``A`` is below 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._check import check_range


@dataclass(frozen=True)
class SampledLaw:
    """The discrete law of the module docstring: effective ``M`` [N s^2/m], ``B`` [N s/m],
    ``K`` [N/m], pre-gain ``k_p``, period ``T`` [s], environment ``k_e`` [N/m]."""

    mass: float
    damping: float
    stiffness: float
    kp: float
    period_s: float
    k_e: float

    def __post_init__(self) -> None:
        check_range("mass", self.mass, 0.0, lo_open=False)
        check_range("damping", self.damping, 0.0)
        check_range("stiffness", self.stiffness, 0.0, lo_open=False)
        check_range("kp", self.kp, 0.0)
        check_range("period_s", self.period_s, 0.0)
        check_range("k_e", self.k_e, 0.0)

    @classmethod
    def io_aic(cls, m: float, b: float, period_s: float, k_e: float) -> SampledLaw:
        """IO-AIC: ``m u'' + b (u' - rho) = c``."""
        return cls(m, b, 0.0, 1.0, period_s, k_e)

    @classmethod
    def effective_ioa(cls, m: float, b: float, beta: float, gamma: float, period_s: float, k_e: float) -> SampledLaw:
        """Eq. (9)-(10): ``(m/beta) u'' + (b/(beta(1-beta))) (u' - rho) = gamma c``."""
        check_range("beta", beta, 0.0, 1.0)
        return cls(m / beta, b / (beta * (1.0 - beta)), 0.0, gamma, period_s, k_e)

    def matrix(self, sigma: float) -> np.ndarray:
        """Closed-loop transition matrix ``A`` (3 x 3) for the state ``(u_k, u_{k-1}, rho_k)``."""
        m, b, k, kp, t, ke = self.mass, self.damping, self.stiffness, self.kp, self.period_s, self.k_e
        a = m / t**2 + b / t + k
        c1 = 2.0 * m / t**2 + b / t
        c2 = -m / t**2
        g = sigma * kp * ke / b  # rho_{k+1} = rho_k - g u_{k-1}
        return np.array(
            [
                [(c1 - kp * ke) / a, (c2 - b * g) / a, b / a],
                [1.0, 0.0, 0.0],
                [0.0, -g, 1.0],
            ]
        )

    def spectral_radius(self, sigma: float) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(self.matrix(sigma)))))

    def sigma_boundary(self, sigma_max: float = 10.0, tol: float = 1e-10) -> float | None:
        """Smallest ``sigma > 0`` at which the loop loses stability: the first unstable point of
        a geometric scan over ``[1e-6, sigma_max]``, refined by bisection on the spectral radius.
        ``None`` if stable over the whole scan; ``0.0`` if unstable already at its start."""
        grid = np.geomspace(1e-6, sigma_max, 600)
        prev = None
        for s in grid:
            if self.spectral_radius(s) >= 1.0:
                break
            prev = s
        else:
            return None
        if prev is None:
            return 0.0
        lo, hi = prev, s
        while hi - lo > tol * hi:
            mid = 0.5 * (lo + hi)
            if self.spectral_radius(mid) < 1.0:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)
