"""Scenario consistency: the checks across tables (each table is valid on its own)."""

from __future__ import annotations

import math

from .errors import ScenarioError
from .tables import ForceParams, Scenario, TimingParams


def desired_force_range(force: ForceParams, timing: TimingParams) -> tuple[float, float]:
    """Lowest and highest ``f_d(t)`` [N] over the run (the profile's extremes, t in [0, duration_s])."""
    lo = hi = force.magnitude_n
    tracking = max(0.0, timing.duration_s - timing.contact_stage_s)
    if force.profile == "sine" and tracking > 0.0:
        lo, hi = lo - force.sine_amplitude_n, hi + force.sine_amplitude_n
    elif force.profile == "slope":
        end = force.magnitude_n + force.slope_n_per_s * tracking
        lo, hi = min(lo, end), max(hi, end)
    return lo, hi


def check_consistency(sc: Scenario) -> None:
    """Checks across tables (each table is valid on its own)."""
    timing, force, plant, surface = sc.timing, sc.force, sc.plant, sc.surface
    frac = sc.strategy.fractional
    if frac.operator == "oustaloup" and frac.oustaloup_w_h >= math.pi / timing.period_s:
        raise ScenarioError(
            f"strategy.fractional.oustaloup_w_h = {frac.oustaloup_w_h!r} is out of range: "
            f"allowed (0, {math.pi / timing.period_s:g}) rad/s (below the Nyquist rate pi / T)"
        )
    if surface.shape != "plane" and plant.model == "onedof":
        raise ScenarioError(f"surface.shape = {surface.shape!r}: the 1-DOF plant has a plane only; allowed: 'plane'")
    flat = surface.shape == "plane" and surface.tilt_error_deg == 0.0
    if surface.normal_estimate != "nominal" and (flat or plant.model == "onedof"):
        raise ScenarioError(
            f"surface.normal_estimate = {surface.normal_estimate!r}: the flat, untilted wall's normal is known; "
            "an estimate needs a workpiece on an arm (surface.shape other than 'plane', or surface.tilt_error_deg); "
            "allowed here: 'nominal'"
        )
    if surface.friction != 0.0 and plant.model == "onedof":
        raise ScenarioError(
            f"surface.friction = {surface.friction!r}: the 1-DOF slider has no tangential motion, so no surface "
            "friction (its friction is the joint's, plant.coulomb_friction_scale); allowed: 0"
        )
    if surface.shape == "freeform":
        y_lo, y_hi = surface.freeform_y_range_m
        if sc.path.stroke_length_m >= y_hi:
            raise ScenarioError(
                f"path.stroke_length_m = {sc.path.stroke_length_m:g}: the strokes leave the freeform patch; "
                f"allowed: below surface.freeform_y_range_m[1] = {y_hi:g} m"
            )
    nyquist_hz = 0.5 / timing.period_s
    if sc.sensor.lowpass == "butterworth" and sc.sensor.cutoff_hz >= nyquist_hz:
        raise ScenarioError(
            f"sensor.cutoff_hz = {sc.sensor.cutoff_hz!r} is out of range: allowed (0, {nyquist_hz:g}) Hz "
            "(below the Nyquist frequency 1 / (2 timing.period_s))"
        )
    lo, hi = desired_force_range(force, timing)
    keys = {
        "constant": "force.magnitude_n",
        "sine": "force.magnitude_n + force.sine_amplitude_n",
        "slope": "force.magnitude_n + force.slope_n_per_s (duration_s - contact_stage_s)",
    }
    if hi >= plant.force_limit_n:
        raise ScenarioError(
            f"{keys[force.profile]}: the desired force reaches {hi:g} N, beyond plant.force_limit_n = "
            f"{plant.force_limit_n:g} N; allowed: below it"
        )
    if lo <= 0.0:
        raise ScenarioError(
            f"force.slope_n_per_s = {force.slope_n_per_s:g}: the desired force falls to {lo:g} N by the end of the run; "
            "allowed: staying above 0 N (a contact pushes)"
        )
    start = -surface.location_error_m + plant.start_offset_m
    if start >= plant.max_excursion_m:
        raise ScenarioError(
            f"plant.max_excursion_m = {plant.max_excursion_m:g}: the tip starts {start:g} m from the surface "
            "(plant.start_offset_m - surface.location_error_m); allowed: beyond that"
        )
    depth = hi / (surface.stiffness_n_per_m - surface.stiffness_amplitude_n_per_m)
    if depth >= plant.max_excursion_m:
        raise ScenarioError(
            f"plant.max_excursion_m = {plant.max_excursion_m:g}: the desired force {hi:g} N needs a penetration of "
            f"{depth:.4g} m on the softest surface (stiffness_n_per_m - stiffness_amplitude_n_per_m); allowed: beyond that"
        )
