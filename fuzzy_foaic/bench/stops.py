"""Why a run stops: the period's checks (:func:`period_checks`, one function that the single
run's :class:`~fuzzy_foaic.bench.loop.Episode` and the batched engine both call), the tracking
stage's contact-loss budget and the ``stop_reason`` message of a stopped run."""

from __future__ import annotations

import math

from numba import njit

from ..scenario import Scenario


def period_checks(f, u, x, reset, tracking, lost, lost_total, period_s, force_limit, excursion, lost_limit, lost_share):
    """The checks of one control period, on worlds as lanes (arrays of one shape) or on one world
    (scalars): the true force ``f`` [N], offset ``u`` [m] and tip ``x`` [m along the normal];
    MuJoCo's ``reset``; ``tracking`` (in the tracking stage, on the force law's clock); the periods
    out of contact in a row and in all, ``lost`` and ``lost_total``, before this one. The limits:
    ``plant.force_limit_n``, ``plant.max_excursion_m``, :func:`contact_lost_limit_s` and
    :func:`lost_share_limit_s`.

    Returns ``(stop, lost, lost_total)``: whether the run stops here (non-finite or reset, beyond
    the force or excursion limit, out of contact too long in one break or in all), and the two
    counters after this period (:func:`stop_message` says why from them)."""
    inf = math.inf  # |v| < inf: v is finite (false for NaN too), for a float and an array alike
    ok = (abs(f) < inf) & (abs(u) < inf) & (abs(x) < inf) & (abs(f) <= force_limit) & (abs(x) <= excursion)
    out = tracking & (f <= 0.0)  # no contact force in the tracking stage
    lost = (lost + 1) * out
    lost_total = lost_total + out
    stop = (ok ^ True) | reset | (out & ((lost * period_s > lost_limit) | (lost_total * period_s > lost_share)))
    return stop, lost, lost_total


_checks = njit(cache=True, nogil=True)(period_checks)
"""One world's checks: :func:`period_checks`'s own source, compiled (for :func:`checks_rows`)."""


@njit(cache=True, nogil=True)
def checks_rows(alive, f, u, x, reset, tracking, lost, lost_total, period_s, force_limit, excursion, lost_limit, lost_share,
                stop):  # fmt: skip  # pragma: no cover - compiled
    """:func:`period_checks` of each world of a batch's ``alive`` (its ``f``, ``u``, ``x``, ``reset``,
    ``tracking`` in ``alive``'s order; its counters and limits by world), the counters updated in
    place, the flags into ``stop``. Returns how many stop."""
    count = 0
    for i in range(alive.shape[0]):
        j = alive[i]
        stop[i], lost[j], lost_total[j] = _checks(
            f[i], u[i], x[i], reset[i], tracking[i], lost[j], lost_total[j], period_s, force_limit[j], excursion[j],
            lost_limit[j], lost_share[j],
        )
        count += stop[i]
    return count


def contact_lost_limit_s(sc: Scenario) -> float:
    """The longest one break of contact may last [s] in the tracking stage: ``plant.contact_lost_tolerance_s``."""
    return sc.plant.contact_lost_tolerance_s + 1e-12


def lost_share_limit_s(sc: Scenario) -> float:
    """The most time [s] the tracking stage may spend out of contact, all breaks together:
    ``plant.contact_lost_max_fraction`` of the stage (``inf`` at 1: no bound)."""
    fraction = sc.plant.contact_lost_max_fraction
    if fraction >= 1.0:
        return math.inf
    return fraction * (sc.timing.duration_s - sc.timing.contact_stage_s) + 1e-12


def stop_message(
    sc: Scenario, t: float, f: float, u: float, x: float, reset: bool, lost: int, lost_total: int = 0
) -> str:
    """The ``stop_reason`` of a run the period's checks stopped at ``t`` [s] (true force ``f`` [N],
    offset ``u`` [m], tip ``x`` [m] along the normal, MuJoCo's ``reset``, ``lost`` consecutive and
    ``lost_total`` periods in all out of contact), the first that applies of: diverged,
    force_limit, runaway, contact_lost (one break too long, or too much of the stage)."""
    plant, timing = sc.plant, sc.timing
    limit = plant.force_limit_n
    if not math.isfinite(f) or not math.isfinite(u) or not math.isfinite(x) or reset:
        return f"diverged: non-finite or reset state at t = {t:.3f} s"
    if abs(f) > limit:
        return f"force_limit: contact force {f:.4g} N at t = {t:.3f} s beyond plant.force_limit_n = {limit:g} N"
    if abs(x) > plant.max_excursion_m:
        side = "inside" if x > 0 else "away from"
        return (
            f"runaway: the tip is {abs(x):.4g} m {side} the surface along the normal at t = {t:.3f} s, "
            f"beyond plant.max_excursion_m = {plant.max_excursion_m:g} m"
        )
    if lost * timing.period_s <= plant.contact_lost_tolerance_s + 1e-12:
        stage = timing.duration_s - timing.contact_stage_s
        return (
            f"contact_lost: out of contact {lost_total * timing.period_s:.3f} s of the {stage:g} s tracking stage "
            f"by t = {t:.3f} s, more than plant.contact_lost_max_fraction = {plant.contact_lost_max_fraction:g} of it"
        )
    since = t - (lost - 1) * timing.period_s
    return (
        f"contact_lost: no contact force from t = {since:.3f} s to {t:.3f} s in the tracking stage, "
        f"longer than plant.contact_lost_tolerance_s = {plant.contact_lost_tolerance_s:g} s"
    )
