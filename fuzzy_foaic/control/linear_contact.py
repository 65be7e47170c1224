"""The simplified interaction model of the paper's Fig. 7.

Ideal position loop (``x = x_c`` one sample later) and a linear spring
environment: ``f_e,k = k_e(t_k) max(x_r + u_{k-1} - x_e, 0)`` with the
reference ``x_r = x_e + delta_p_e`` (the location error). Used to check the
strategies against closed forms and to study the sigma bound; the MuJoCo plants
live in :mod:`fuzzy_foaic.bench.loop`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .builtin_laws import AdmittanceStrategy


def simulate_linear(
    strategy: AdmittanceStrategy,
    duration_s: float,
    f_d: Callable[[float], float] | float,
    k_e: Callable[[float], float] | float = 4000.0,
    location_error_m: float = 0.0,
    bilateral: bool = False,
) -> dict[str, np.ndarray]:
    """Run ``strategy`` on the Fig. 7 model; return ``t``, ``f_e``, ``f_d``, ``u``, ``sigma``, ``rho`` arrays.

    ``f_d`` [N] and ``k_e`` [N/m] are constants or functions of time [s];
    ``location_error_m`` is ``delta_p_e`` (positive: the surface is estimated
    deeper than it is). ``bilateral`` makes the spring pull too (no loss of
    contact): the small-signal linear model of the stability analysis.
    """
    f_d_fn = f_d if callable(f_d) else (lambda t, v=float(f_d): v)
    k_e_fn = k_e if callable(k_e) else (lambda t, v=float(k_e): v)
    period = strategy.period_s
    n = int(round(duration_s / period)) + 1
    out = {key: np.zeros(n) for key in ("t", "f_e", "f_d", "u", "sigma", "rho")}
    strategy.reset()
    u = 0.0
    for k in range(n):
        t = k * period
        d = location_error_m + u
        f_e = k_e_fn(t) * (d if bilateral else max(d, 0.0))
        fd = f_d_fn(t)
        u = strategy.step(f_e, fd)
        out["t"][k] = t
        out["f_e"][k] = f_e
        out["f_d"][k] = fd
        out["u"][k] = u
        out["sigma"][k] = strategy.sigma
        out["rho"][k] = strategy.rho
    return out
