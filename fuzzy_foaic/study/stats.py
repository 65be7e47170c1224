"""Statistics of a study, in the practice of rliable (Agarwal et al., NeurIPS 2021) for comparing
methods over many runs: robust aggregates with bootstrap intervals, probabilities of improvement
and performance profiles, plus failure rates with Wilson intervals.

Every metric here is "lower is better". A missing value (``None``/NaN: never settled, no
tracking stage reached) counts as the worst possible one (``+inf``) in rankings, win rates and
profiles, and so does every metric of a FAILED run (:func:`ranked_value`: a run stopped early
measured only the part it reached, e.g. no overshoot before a contact it never made); missing
values are left out of the aggregates (median, IQM, percentiles), whose ``n`` says how many
values they cover.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats as sps

Z95 = float(sps.norm.ppf(0.975))
"""The two-sided 95 % normal quantile, 1.959964..."""


def wilson_interval(successes: float, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``successes / n`` (Wilson 1927):

    ``(p + z^2 / 2n  -/+  z sqrt(p (1 - p) / n + z^2 / 4n^2)) / (1 + z^2 / n)``, ``p = successes / n``.
    A fractional ``successes`` (ties counted as halves) is allowed. ``(nan, nan)`` for ``n = 0``.
    """
    if n <= 0:
        return (math.nan, math.nan)
    if not 0.0 <= successes <= n:
        raise ValueError(f"successes = {successes!r} is out of range: allowed [0, {n}]")
    p = successes / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    lo = 0.0 if successes == 0 else max(0.0, centre - half)  # exact ends (no rounding past p)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


def iqm(values) -> float:
    """Interquartile mean: the mean after dropping ``floor(n / 4)`` values from each end
    (``scipy.stats.trim_mean(x, 0.25)``, as rliable)."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return math.nan
    return float(sps.trim_mean(x, 0.25))


def _iqm_axis(x, axis=-1):
    return sps.trim_mean(x, 0.25, axis=axis)


def bootstrap_ci(values, statistic=_iqm_axis, seed: int = 0, n_resamples: int = 2000) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of ``statistic`` (default: the IQM), seeded
    (``scipy.stats.bootstrap``). ``(nan, nan)`` for fewer than two values."""
    x = np.asarray(values, dtype=float)
    if x.size < 2:
        return (math.nan, math.nan)
    if np.all(x == x[0]):
        v = float(statistic(x))
        return (v, v)
    res = sps.bootstrap(
        (x,),
        statistic,
        n_resamples=n_resamples,
        confidence_level=0.95,
        method="percentile",
        vectorized=True,
        rng=np.random.default_rng(seed),
    )
    return (float(res.confidence_interval.low), float(res.confidence_interval.high))


def aggregate(values, seed: int = 0) -> dict:
    """``n`` (finite values), ``median``, ``iqm`` with its 95 % bootstrap interval ``iqm_ci``,
    ``p05`` and ``p95`` (linear interpolation, numpy's default) of the finite values."""
    x = np.asarray([v for v in values if v is not None], dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0, "median": None, "iqm": None, "iqm_ci": [None, None], "p05": None, "p95": None}
    lo, hi = bootstrap_ci(x, seed=seed)
    return {
        "n": int(x.size),
        "median": float(np.median(x)),
        "iqm": iqm(x),
        "iqm_ci": [_none_if_nan(lo), _none_if_nan(hi)],
        "p05": float(np.percentile(x, 5)),
        "p95": float(np.percentile(x, 95)),
    }


def failure_rate(failed) -> dict:
    """Fraction of failed runs with its 95 % Wilson interval."""
    f = np.asarray(failed, dtype=bool)
    k, n = int(f.sum()), int(f.size)
    lo, hi = wilson_interval(k, n)
    return {"failed": k, "n": n, "rate": k / n if n else None, "ci": [_none_if_nan(lo), _none_if_nan(hi)]}


def ranked_value(row: dict, metric: str):
    """``row[metric]`` as a ranking sees it: ``None`` (the worst) for a failed run (``row["failed"]``)."""
    return None if row.get("failed") else row[metric]


def as_costs(matrix) -> np.ndarray:
    """``(samples, strategies)`` float array with ``None``/NaN replaced by ``+inf`` (worst)."""
    m = np.array([[math.inf if v is None else float(v) for v in row] for row in matrix], dtype=float)
    m[np.isnan(m)] = math.inf
    return m


def probability_first(costs) -> list[dict]:
    """Per strategy (column): the probability that it ranks first (lowest cost) on a sample,
    ties shared equally, with a Wilson interval over the samples."""
    c = np.asarray(costs, dtype=float)
    n, k = c.shape
    share = np.zeros(k)
    for row in c:
        best = np.min(row)
        winners = row == best
        share[winners] += 1.0 / winners.sum()
    out = []
    for j in range(k):
        lo, hi = wilson_interval(float(share[j]), n)
        out.append({"p": float(share[j] / n), "ci": [lo, hi]})
    return out


def win_rates(costs) -> list[list[dict | None]]:
    """``[i][j]``: the fraction of samples where strategy ``i`` beats ``j`` (lower cost; a tie
    counts a half), with a Wilson interval; ``None`` on the diagonal."""
    c = np.asarray(costs, dtype=float)
    n, k = c.shape
    out: list[list[dict | None]] = []
    for i in range(k):
        line: list[dict | None] = []
        for j in range(k):
            if i == j:
                line.append(None)
                continue
            a, b = c[:, i], c[:, j]
            both_inf = np.isinf(a) & np.isinf(b)
            wins = float(np.sum(a < b) + 0.5 * np.sum((a == b) | both_inf))
            lo, hi = wilson_interval(wins, n)
            line.append({"rate": wins / n, "ci": [lo, hi]})
        out.append(line)
    return out


def performance_profile(values, taus) -> np.ndarray:
    """Fraction of samples with a value ``<= tau`` for each ``tau`` (missing values never count)."""
    x = np.asarray([math.inf if v is None else float(v) for v in values], dtype=float)
    x[np.isnan(x)] = math.inf
    t = np.asarray(taus, dtype=float)
    if x.size == 0:
        return np.full(t.shape, math.nan)
    return np.mean(x[None, :] <= t[:, None], axis=1)


def _none_if_nan(v: float):
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else v
