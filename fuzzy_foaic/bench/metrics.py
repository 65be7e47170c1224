"""Per-run metrics. Their names are part of the output format (results.json/csv, tables).

All forces are the TRUE normal contact force ``f_e`` [N] (MuJoCo's contact
solution), not the sensor estimate the strategy sees.
"""

from __future__ import annotations

import math

import numpy as np

METRIC_NAMES = (
    "contact_time_s",
    "peak_force_n",
    "overshoot_pct",
    "overshoot_settled_pct",
    "settling_time_s",
    "rms_error_n",
    "max_abs_error_n",
    "rms_error_pct",
    "max_error_pct",
    "contact_lost_s",
    "guard_trips",
    "guarded_s",
    "path_error_rms_m",
    "tool_axis_error_rms_deg",
    "stable",
    "wall_time_s",
    "real_time_factor",
)

SETTLING_BAND = 0.02
"""Settling: ``|f_e - f_d| <= 2 % f_d`` from then on."""
SETTLED_WINDOW_S = 0.2
"""``overshoot_settled_pct``'s settled force: the mean ``f_e`` over the contact stage's last this
many seconds [s] (the whole stage when it is shorter)."""
SETTLING_DWELL_S = 0.5
"""Settling also needs the band held this long [s] before the run's last sample: a signal that
enters the band in the last samples has not shown that it stays (not settled: null)."""


def compute_metrics(
    t: np.ndarray,
    f_e: np.ndarray,
    f_d: np.ndarray,
    contact_stage_s: float,
    stable: bool,
    wall_time_s: float,
    duration_s: float,
    period_s: float | None = None,
    settling_dwell_s: float = SETTLING_DWELL_S,
) -> dict[str, float | bool | None]:
    """Metrics of one run from its samples (``t`` [s], ``f_e``, ``f_d`` [N]).

    * ``contact_time_s``: first sample with ``f_e > 0`` (null if none).
    * ``peak_force_n``: max ``f_e`` in the contact stage ``t < contact_stage_s``.
    * ``overshoot_pct``: max of ``100 (f_e - f_d) / f_d`` in the contact stage, floored at 0.
    * ``overshoot_settled_pct``: max of ``100 (f_e - f_s) / f_s`` in the contact stage, floored at
      0, where ``f_s`` is the force the run settles to: the mean ``f_e`` over the samples of the
      stage's last :data:`SETTLED_WINDOW_S` (``contact_stage_s - 0.2 <= t < contact_stage_s``; the
      whole stage when shorter). Null when ``f_s <= 0`` (no contact at the stage's end) or the run
      stopped before the stage's end.
    * ``settling_time_s``: first time ``t_s`` after which ``|f_e - f_d| <= 2 % f_d`` holds to the
      end, the end at least ``settling_dwell_s`` (:data:`SETTLING_DWELL_S`) later: null if it never
      enters the band for good, enters it less than the dwell before the end (not decidable:
      not settled), or the run is unstable and left the band.
    * ``rms_error_n``, ``max_abs_error_n``: over the tracking stage ``t >= contact_stage_s``;
      ``rms_error_pct`` and ``max_error_pct`` are those over the mean ``f_d`` of that stage, in %.
    * ``contact_lost_s``: time out of contact in the tracking stage [s]: the periods with
      ``f_e <= 0`` times the period ``period_s`` (the samples' spacing when not given); 0 when
      the run never lost contact there, null without a tracking stage.
    * ``stable``: the run reached its end with a finite state and bounded force.
    * ``wall_time_s``, ``real_time_factor`` (simulated / wall time).

    An unstable run's error metrics cover the samples it reached.
    """
    contact = t < contact_stage_s
    tracking = ~contact
    err = f_e - f_d
    touched = np.nonzero(f_e > 0.0)[0]
    out: dict[str, float | bool | None] = {name: None for name in METRIC_NAMES}
    out["contact_time_s"] = float(t[touched[0]]) if touched.size else None
    if contact.any():
        out["peak_force_n"] = float(np.max(f_e[contact]))
        out["overshoot_pct"] = max(0.0, float(np.max(100.0 * err[contact] / f_d[contact])))
        out["overshoot_settled_pct"] = overshoot_settled_pct(t, f_e, contact_stage_s)
    outside = np.nonzero(np.abs(err) > SETTLING_BAND * np.abs(f_d))[0]
    settled = None
    if not outside.size:
        settled = float(t[0]) if len(t) else None
    elif outside[-1] < len(t) - 1 and stable:
        settled = float(t[outside[-1] + 1])
    if settled is not None and float(t[-1]) - settled >= settling_dwell_s - 1e-9:
        out["settling_time_s"] = settled
    if tracking.any():
        e = err[tracking]
        rms = float(np.sqrt(np.mean(e * e)))
        peak = float(np.max(np.abs(e)))
        mean_fd = float(np.mean(f_d[tracking]))
        out["rms_error_n"] = rms
        out["max_abs_error_n"] = peak
        out["rms_error_pct"] = 100.0 * rms / mean_fd
        out["max_error_pct"] = 100.0 * peak / mean_fd
        if period_s is None:
            period_s = float(t[1] - t[0]) if len(t) > 1 else 0.0
        out["contact_lost_s"] = float(np.count_nonzero(f_e[tracking] <= 0.0)) * period_s
    out["stable"] = bool(stable)
    out["wall_time_s"] = float(wall_time_s)
    out["real_time_factor"] = float(duration_s / wall_time_s) if wall_time_s > 0 else math.inf
    return out


def overshoot_settled_pct(t: np.ndarray, f_e: np.ndarray, contact_stage_s: float) -> float | None:
    """The contact stage's peak over the force it settles to, in % (``compute_metrics``' definition;
    null without a settled contact force)."""
    contact = t < contact_stage_s
    window = contact & (t >= contact_stage_s - SETTLED_WINDOW_S - 1e-9)  # (1e-9 s: t = k T rounds)
    if not window.any() or t[-1] < contact_stage_s:  # stopped before the stage's end
        return None
    settled = float(np.mean(f_e[window]))
    if settled <= 0.0:
        return None
    return max(0.0, 100.0 * (float(np.max(f_e[contact])) - settled) / settled)
