"""Sobol sensitivity indices of a study's metrics to its varied keys (SALib).

With ``sampler = "saltelli"`` the samples are SALib's Sobol-index design on the unit cube
(Saltelli 2002; Saltelli et al. 2010), mapped through each key's inverse CDF: the indices are
those of the metric as a function of the keys' unit samples, i.e. of the keys with their
distributions. SALib's ``analyze.sobol`` gives the first-order index ``S1`` (Jansen/Saltelli
estimator) and the total index ``ST`` (Jansen) with bootstrap 95 % intervals.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .sampler import unit_problem


def sobol_indices(names: tuple[str, ...], y, seed: int = 0, num_resamples: int = 200) -> dict | None:
    """First-order and total indices of ``y`` (in the order of SALib's Saltelli design for
    ``len(names)`` variables, without second-order terms); ``None`` if ``y`` has a missing or
    non-finite value or no variance over the base rows A and B (the indices are then undefined).
    The bootstrap intervals are drawn from ``numpy.random.default_rng(seed)``: the same ``y`` and
    seed give the same intervals, seed 0 included."""
    from SALib.analyze import sobol as salib_sobol

    y = np.asarray([math.nan if v is None else float(v) for v in y], dtype=float)
    if y.size == 0 or not np.all(np.isfinite(y)) or np.ptp(y) == 0.0:
        return None
    d = len(names)
    if y.size % (d + 2):
        raise ValueError(f"{y.size} values do not form a Saltelli design for {d} variables (N (D + 2))")
    blocks = y.reshape(-1, d + 2)
    if np.ptp(np.r_[blocks[:, 0], blocks[:, -1]]) == 0.0:
        return None  # the estimators divide by the variance over the A and B rows
    with warnings.catch_warnings():  # SALib warns when a bootstrap resample is constant (a 0/1 outcome)
        warnings.simplefilter("ignore", UserWarning)
        res = salib_sobol.analyze(
            unit_problem(d, names), y, calc_second_order=False, num_resamples=num_resamples,
            seed=np.random.default_rng(seed),  # a Generator: SALib takes an int seed of 0 for "unseeded"
        )
    return {
        name: {
            "S1": float(res["S1"][i]),
            "S1_conf": float(res["S1_conf"][i]),
            "ST": float(res["ST"][i]),
            "ST_conf": float(res["ST_conf"][i]),
        }
        for i, name in enumerate(names)
    }


def morris_indices(names: tuple[str, ...], x_unit, y, seed: int = 0, num_resamples: int = 200) -> dict | None:
    """Morris elementary-effect statistics of ``y`` over the design ``x_unit`` (the unit-cube
    trajectories of :func:`.sampler.unit_samples` with ``morris``): ``mu_star`` (mean absolute
    effect, Campolongo et al. 2007) with its bootstrap 95 % half-width and ``sigma`` (spread: a
    non-linear or interacting key). ``None`` if ``y`` has a non-finite value or no variance."""
    from SALib.analyze import morris as salib_morris

    from .sampler import MORRIS_LEVELS

    y = np.asarray([math.nan if v is None else float(v) for v in y], dtype=float)
    if y.size == 0 or not np.all(np.isfinite(y)) or np.ptp(y) == 0.0:
        return None
    x = np.asarray(x_unit, dtype=float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        res = salib_morris.analyze(
            unit_problem(len(names), names), x, y, num_resamples=num_resamples, num_levels=MORRIS_LEVELS, seed=seed
        )
    return {
        name: {
            "mu_star": float(res["mu_star"][i]),
            "mu_star_conf": float(res["mu_star_conf"][i]),
            "sigma": float(res["sigma"][i]),
        }
        for i, name in enumerate(names)
    }
