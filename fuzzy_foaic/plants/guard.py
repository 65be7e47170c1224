"""The force guard: a reflex that protects the part, distinct from the divergence stop.

With ``plant.force_guard_n = F_g > 0`` the loop passes every commanded tip position
through :class:`ForceGuard` before the inner loop:

* **trip**: when the force the controller sees (the processed sensor reading,
  :mod:`fuzzy_foaic.plants.sensor`) exceeds ``F_g``, the guard takes over the command;
* **retract**: while guarding, the commanded tip moves back along the normal (away from
  the surface) at ``force_guard_retract_m_s`` [m/s] from the last command sent,
  ``x_c,k = x_c,k-1 - v T``, whatever the strategy asks;
* **release**: once the force falls below ``force_guard_release_fraction F_g``, the
  strategy's command is given back, approached no faster than ``v`` (``x_c,k = min(x_s,
  x_c,k-1 + v T)`` until it is reached), so the release is not a step.

The strategy keeps running during the reflex (it is not told; an integrating law winds
up, as it would on a robot whose safety layer overrides it). The run records
``guard_trips`` (how many times it took over) and ``guarded_s`` (time spent retracting).
The divergence stop at ``plant.force_limit_n`` is unchanged and independent: the guard
only lowers the command; a run beyond the limit still stops as unstable.
"""

from __future__ import annotations


class ForceGuard:
    """Trip / retract / release of the commanded tip along the normal (module docstring).

    Args:
        trip_n: ``F_g`` [N]: above it the guard trips.
        release_fraction: the guard releases below ``release_fraction F_g`` (hysteresis).
        retract_m_s: retraction (and return) speed ``v`` [m/s] of the commanded tip.
        period_s: control period ``T`` [s].
    """

    def __init__(self, trip_n: float, release_fraction: float, retract_m_s: float, period_s: float) -> None:
        self.trip_n = float(trip_n)
        self.release_n = float(release_fraction) * self.trip_n
        self.step_m = float(retract_m_s) * period_s
        self.period_s = period_s
        self.reset()

    def reset(self) -> None:
        self.active = False
        """Guarding now (retracting)."""
        self.returning = False
        """Released, the command not yet back to the strategy's."""
        self.trips = 0
        self.guarded_periods = 0

    @property
    def guarded_s(self) -> float:
        """Time spent guarding (retracting) [s]."""
        return self.guarded_periods * self.period_s

    def command(self, f_obs: float, x_strategy: float, x_prev: float) -> float:
        """The tip command [m along n] for the strategy's ``x_strategy``, given the observed
        force ``f_obs`` [N] and the command sent the period before, ``x_prev``."""
        if self.active:
            if f_obs < self.release_n:
                self.active = False
                self.returning = True
        elif f_obs > self.trip_n:
            self.active = True
            self.returning = False
            self.trips += 1
        if self.active:
            self.guarded_periods += 1
            return x_prev - self.step_m
        if self.returning:
            limit = x_prev + self.step_m
            if x_strategy > limit:
                return limit
            self.returning = False
        return x_strategy
