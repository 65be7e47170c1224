"""The force guard (fuzzy_foaic.plants.guard): trip, retract at the set speed, release."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzy_foaic.assets import scenarios_dir
from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.plants.guard import ForceGuard
from fuzzy_foaic.scenario import ScenarioError, load_scenario

T = 0.004


def test_guard_state_machine_by_hand():
    g = ForceGuard(trip_n=10.0, release_fraction=0.5, retract_m_s=0.01, period_s=T)
    step = 0.01 * T
    assert g.command(9.0, 0.003, 0.002) == 0.003  # below the trip: the strategy's command
    x = g.command(10.5, 0.004, 0.003)  # trips: back from the last command sent
    assert g.trips == 1 and g.active and x == pytest.approx(0.003 - step)
    x = g.command(6.0, 0.005, x)  # above the release (5 N): still retracting
    assert x == pytest.approx(0.003 - 2 * step)
    x = g.command(4.0, 0.005, x)  # released: returns no faster than v
    assert not g.active and x == pytest.approx(0.003 - step)
    x = g.command(4.0, x + 0.1 * step, x)  # the strategy's command is within reach
    assert not g.returning
    assert g.guarded_periods == 2 and g.guarded_s == pytest.approx(2 * T)


def _run(**plant):
    overrides = {"timing.duration_s": 2.0, "timing.contact_stage_s": 1.0}
    overrides.update({f"plant.{k}": v for k, v in plant.items()})
    sc = load_scenario(scenarios_dir() / "onedof-constant.toml", overrides)
    return run(RunSpec("io-ic", "io-ic", sc))


def test_guard_trips_retracts_and_lowers_the_peak():
    free = _run()
    assert free.metrics["guard_trips"] == 0 and free.metrics["guarded_s"] == 0.0
    assert free.metrics["peak_force_n"] > 11.0  # IO-IC overshoots the 10 N set point by ~14 %
    guarded = _run(force_guard_n=10.5, force_guard_release_fraction=0.9, force_guard_retract_m_s=0.02)
    m, tr = guarded.metrics, guarded.traces
    assert guarded.stop_reason is None and m["stable"]
    assert m["guard_trips"] >= 1 and m["guarded_s"] > 0.0
    # while guarding the command steps back by v T each period
    dx = np.diff(tr["x_c"])
    retreating = np.isclose(dx, -0.02 * T, rtol=1e-9, atol=1e-15)
    assert retreating.sum() == pytest.approx(round(m["guarded_s"] / T), abs=m["guard_trips"])
    # the peak true force stays below the unguarded one and near the guard
    assert m["peak_force_n"] < free.metrics["peak_force_n"]
    assert m["peak_force_n"] < 10.5 * 1.05


def test_guard_off_leaves_the_run_unchanged():
    free = _run()
    off = _run(force_guard_n=0.0)
    np.testing.assert_array_equal(free.traces["f_e"], off.traces["f_e"])


def test_guard_must_be_below_the_force_limit():
    with pytest.raises(ScenarioError, match=r"plant\.force_guard_n"):
        load_scenario(scenarios_dir() / "onedof-constant.toml", {"plant.force_guard_n": 2000.0})
