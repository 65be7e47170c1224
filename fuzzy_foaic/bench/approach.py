"""The guarded approach (``plant.approach = "guarded"``), for the single run and the batched engine.

A real cell brings the tool to the part under position control and hands over to the force law
at first contact. Here, per control period ``k`` (``t = k T``) of a guarded world:

- **approach** (before the handover): the command is ``x_s + v t`` along the normal (``x_s`` the
  start, ``x_r - plant.start_offset_m``; ``v = plant.approach_speed_m_s``), the strategy is not
  stepped, the offset recorded is 0 and ``f_d`` is its value at the start of the contact stage;
- **handover**, at the first period ``k_h`` whose measured force (the one the controller sees)
  exceeds ``plant.contact_threshold_n``: the strategy steps from then on, from its reset state,
  and its offset adds to ``x_s + v t_h`` (``t_h = k_h T``), where the approach's reference is at
  that period: the command does not jump;
- after it, the run's own clock for the force law is ``tau = (k - k_h) T``: ``f_d(tau)``, the
  contact stage ``tau < timing.contact_stage_s``, the contact-loss checks and every metric count
  from the handover (the traces keep the run's time ``t``). The run still ends at
  ``timing.duration_s``, so the approach's time comes out of the tracking stage; a run that never
  hands over never makes contact (a failed run, its metrics empty).

Both engines call these functions with the same integers and floats, so a guarded world gives the
same numbers alone and in a batch, bit for bit (tested).
"""

from __future__ import annotations

import numpy as np

GUARDED = "guarded"


def is_guarded(scenario) -> bool:
    """The scenario approaches the surface guarded (``plant.approach = "guarded"``)."""
    return scenario.plant.approach == GUARDED


def start_position(scenario) -> float:
    """``x_s``: where the tip starts along the normal [m], ``x_r - plant.start_offset_m``."""
    return scenario.surface.location_error_m - scenario.plant.start_offset_m


def approach_reference(start_m, speed_m_s, k, period_s: float):
    """The approach's reference at period ``k`` [m along n]: ``x_s + v (k T)`` (scalars or arrays)."""
    return start_m + speed_m_s * (k * period_s)


def metric_traces(traces: dict, k_h: int | None, period_s: float) -> tuple[dict, int]:
    """The traces the metrics read: from the handover on, their time ``tau = (k - k_h) T``;
    ``(traces, periods)``. ``k_h`` ``None``: no handover (no period)."""
    reached = len(traces["t"])
    start = reached if k_h is None else min(k_h, reached)
    out = {name: arr[start:] for name, arr in traces.items()}
    out["t"] = (np.arange(start, reached) - start) * period_s
    return out, reached - start


class Handover:
    """Per world: guarded or not, and its handover period (``-1`` while it approaches)."""

    def __init__(self, n: int) -> None:
        self.guarded = np.zeros(n, dtype=bool)
        self.k_h = np.zeros(n, dtype=np.intp)
        """The handover period of a guarded world (``-1`` before it); 0 for the others (``tau = t``)."""
        self.start = np.zeros(n)
        self.speed = np.zeros(n)
        self.threshold = np.zeros(n)
        self.any = False
        """Some world is guarded (kept by :meth:`setup`)."""

    def setup(self, i: int, scenario) -> None:
        """World ``i`` runs ``scenario`` from ``t = 0``."""
        g = is_guarded(scenario)
        self.guarded[i] = g
        self.k_h[i] = -1 if g else 0
        self.start[i] = start_position(scenario)
        self.speed[i] = scenario.plant.approach_speed_m_s
        self.threshold[i] = scenario.plant.contact_threshold_n
        self.any = bool(self.guarded.any())

    def waiting(self, worlds: np.ndarray) -> np.ndarray:
        """Which of ``worlds`` still approach (before their handover)."""
        return self.k_h[worlds] < 0

    def update(self, worlds: np.ndarray, k: np.ndarray, f_obs: np.ndarray) -> np.ndarray:
        """Hand over the approaching worlds of ``worlds`` (at periods ``k``) whose measured force
        ``f_obs`` exceeds their threshold; the worlds handed over now."""
        now = (self.k_h[worlds] < 0) & (f_obs > self.threshold[worlds])
        self.k_h[worlds[now]] = k[now]
        return worlds[now]

    def tau(self, worlds: np.ndarray, k: np.ndarray, period_s: float) -> np.ndarray:
        """The force law's time [s]: ``(k - k_h) T`` (``k T`` without a guarded approach; 0 while approaching)."""
        k_h = self.k_h[worlds]
        return (k - np.where(k_h < 0, k, k_h)) * period_s

    def references(self, worlds: np.ndarray, k: np.ndarray, period_s: float, others: np.ndarray) -> np.ndarray:
        """The references the offsets add to: ``others`` (the plants' own, for the worlds not
        guarded), the approach's at ``k`` while approaching, at ``k_h`` after the handover."""
        g = self.guarded[worlds]
        if not g.any():
            return others
        k_h = self.k_h[worlds]
        at = np.where(k_h < 0, k, k_h)
        guarded = approach_reference(self.start[worlds], self.speed[worlds], at, period_s)
        return np.where(g, guarded, others)
