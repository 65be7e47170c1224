"""What a controller's author trips over (issue 24): a NaN offset blamed on the strategy, the
conformance check that fails broken controllers, parameter ranges whatever the base class,
signals in the recordings, the plug-in's version in the records, the README's own example."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from fuzzy_foaic.bench.batch import run_lockstep
from fuzzy_foaic.bench.loop import RunSpec, run
from fuzzy_foaic.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
SHORT = {"timing.duration_s": 0.6, "timing.contact_stage_s": 0.3}


def _module(monkeypatch, name: str, **attrs) -> None:
    """A module ``name`` holding ``attrs`` (importable as ``name:attr`` for this test)."""
    module = type(sys)(name)
    for key, value in attrs.items():
        setattr(module, key, value)
    monkeypatch.setitem(sys.modules, name, module)


class _NaNAfter:
    """An integral force law whose offset turns NaN from its 51st step (t = 50 T = 0.2 s)."""

    def __init__(self, period_s):
        self.period_s = period_s

    def reset(self):
        self.k, self.u = 0, 0.0

    def step(self, f_e, f_d):
        self.k += 1
        self.u += 2e-6 * (f_d - f_e)
        return float("nan") if self.k > 50 else self.u


# ----------------------------------------------------------------------------- 4: a NaN offset


def test_a_nan_offset_is_the_strategys_error_in_both_engines(monkeypatch):
    _module(monkeypatch, "ff_nan", NaNAfter=_NaNAfter)
    sc = load_scenario(SCENARIOS / "onedof-constant.toml", SHORT)
    spec = RunSpec("nan", "ff_nan:NaNAfter", sc)
    single = run(spec)
    assert single.stop_reason == "strategy_error: step() returned nan at t = 0.200 s"
    assert len(single.traces["t"]) == 50 and np.all(np.isfinite(single.traces["u"]))
    other = RunSpec("io-ic", "io-ic", sc)
    batch = run_lockstep([spec, other])
    assert batch[0].stop_reason == single.stop_reason
    assert np.array_equal(batch[0].traces["u"], single.traces["u"])
    assert batch[1].stop_reason is None and batch[1].metrics["stable"]
