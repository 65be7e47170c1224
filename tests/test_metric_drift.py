"""The loop's speed-ups keep the physics: every default run's metrics within 0.1 % of f_d of the
metrics computed before them (``tests/data/reference_metrics.json``, 72 runs of the landed
reproduction, with k_e and the friction updated every physics substep)."""

import json
from pathlib import Path

import pytest

from fuzzy_foaic.bench.runner import default_scenarios, plan, run_many
from fuzzy_foaic.scenario import load_scenario

REFERENCE = json.loads((Path(__file__).parent / "data" / "reference_metrics.json").read_text())["runs"]
F_D_N = 10.0  # the force of every default scenario's contact stage
FORCE_TOL_N = 1e-3 * F_D_N
"""0.1 % of f_d, for the force metrics [N]; the percentage metrics are in % of f_d: 0.1 points."""
FORCE_METRICS = ("peak_force_n", "rms_error_n", "max_abs_error_n")
PCT_METRICS = ("overshoot_pct", "rms_error_pct", "max_error_pct")


@pytest.fixture(scope="module")
def current():
    in_reference = {r["scenario"] for r in REFERENCE}  # the flat-wall runs (issue 15 added curved ones)
    scenarios = [sc for sc in (load_scenario(p) for p in default_scenarios()) if sc.name in in_reference]
    assert {sc.force.magnitude_n for sc in scenarios} == {F_D_N}
    specs = plan(scenarios, None)
    return {(s.scenario.name, s.label): r.metrics for s, r in zip(specs, run_many(specs, jobs=2))}


def test_every_reference_run_still_runs(current):
    """Scenarios added since have no former metrics; every one that had them runs as before."""
    assert set(current) == {(r["scenario"], r["label"]) for r in REFERENCE}


@pytest.mark.parametrize("ref", REFERENCE, ids=lambda r: f"{r['scenario']}/{r['label']}")
def test_metrics_within_a_tenth_of_a_percent_of_f_d(current, ref):
    now, before = current[(ref["scenario"], ref["label"])], ref["metrics"]
    assert now["stable"] == before["stable"]
    for name in FORCE_METRICS:
        assert now[name] == pytest.approx(before[name], abs=FORCE_TOL_N), name
    for name in PCT_METRICS:
        assert now[name] == pytest.approx(before[name], abs=0.1), name
    # the first touch: within one control period
    assert now["contact_time_s"] == pytest.approx(before["contact_time_s"], abs=0.004 + 1e-9)
