"""The claims table's logic on small synthetic tables (no runs): the two overshoot readings, the
counterfactual of a failing claim, FO-IC's steady-state lead."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fuzzy_foaic.report.claim_readings import (
    counterfactual,
    counterfactual_line,
    default_value,
    holds_at_defaults,
    outcomes_by_reading,
    reading_groups,
    steady_state_lead,
)
from fuzzy_foaic.report.comparative_claims import CLAIMS, HEADLINE, sample_costs
from fuzzy_foaic.study import load_study

STUDIES = Path(__file__).resolve().parent.parent / "scenarios" / "studies"
NAMES = ["io-ic", "io-aic", "fuzzy-io-aic", "fo-ic", "fo-aic", "fuzzy-fo-aic"]


def _rows(ov: list[dict], settled: list[dict]) -> list[dict]:
    return [
        {"sample": i, "strategy": s, "overshoot_pct": ov[i][s], "overshoot_settled_pct": settled[i][s], "rms_error_pct": 1.0}
        for i in range(len(ov))
        for s in NAMES
    ]


def test_a_claim_is_judged_under_both_overshoot_readings():
    """FO-IC settles 20 % below f_d: its peak over f_d is 0 %, over its own settled force 25 %;
    Fuzzy-FO-AIC peaks 2 % over both. The headline fails on the first reading, holds on the second."""
    ov = {"io-ic": 14.0, "io-aic": 90.0, "fuzzy-io-aic": 55.0, "fo-ic": 0.0, "fo-aic": 40.0, "fuzzy-fo-aic": 2.0}
    settled = {**ov, "fo-ic": 25.0, "io-ic": 40.0}
    costs = sample_costs(_rows([ov], [settled]), NAMES, ("overshoot_pct", "overshoot_settled_pct", "rms_error_pct"))
    by = outcomes_by_reading(HEADLINE, costs)
    assert by["overshoot_pct"].tolist() == [0.0] and by["overshoot_settled_pct"].tolist() == [1.0]
    assert holds_at_defaults(HEADLINE, costs[0]) == {"overshoot_pct": False, "overshoot_settled_pct": True}
    track = next(c for c in CLAIMS if c.text == "IO-IC and FO-IC track worst")
    assert set(outcomes_by_reading(track, costs)) == {"overshoot_pct"}  # not an overshoot claim: one reading
    pair = next(c for c in CLAIMS if c.text == "FO-IC and Fuzzy-FO-AIC suppress the overshoot best")
    assert outcomes_by_reading(pair, costs)["overshoot_pct"].tolist() == [1.0]
    assert outcomes_by_reading(pair, costs)["overshoot_settled_pct"].tolist() == [1.0]  # 2 and 25 below 40


@pytest.fixture(scope="module")
def study():
    return load_study(STUDIES / "onedof-paper-choices.toml")


def _values(study, n: int, seed: int = 0) -> list[dict]:
    """``n`` synthetic samples of the study's keys: each key drawn uniformly over its range (its
    distribution's quantile of a uniform draw) or its choices."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        v = {}
        for d in study.vary:
            v[d.key] = d.args[int(rng.integers(len(d.args)))] if d.kind == "choice" else d.value(float(rng.uniform()))
        out.append(v)
    return out


def test_the_counterfactual_is_the_smallest_change_away_from_the_defaults(study):
    """The claim holds exactly when k_d is in its lower half (the default 500 N/m is in the upper, the
    log-uniform range's midpoint being 447 N/m: a change) and fails otherwise: the counterfactual is
    that one change, holding in 100 %."""
    values = _values(study, 64)
    key = "strategy.impedance.stiffness"
    d = next(d for d in study.vary if d.key == key)
    mid = d.value(0.5)
    assert default_value(study.scenario, key) == 500.0 and 500.0 > mid
    held = np.array([1.0 if v[key] <= mid else 0.0 for v in values])
    changes, frac, (lo, hi), n, holds = counterfactual(study, values, held)
    assert holds and changes == [(key, f"<= {mid:.4g}")] and frac == 1.0
    assert n == int(held.sum()) and lo > 0.85 and hi == pytest.approx(1.0)
    line = counterfactual_line(HEADLINE, "overshoot_settled_pct", (changes, frac, (lo, hi), n, holds))
    assert "peak over the settled force" in line and f"`{key}` <= {mid:.4g}" in line and f"of those {n} samples" in line
    # the default's own reading is not a change: a claim that holds only where k_d is high gets none of k_d
    low = 1.0 - held
    cf = counterfactual(study, values, low)
    assert all(k != key for k, _ in cf[0])


def test_a_counterfactual_needs_two_keys_when_one_does_not_reach_half(study):
    """The claim holds where k_d is low AND the feedforward is on (false by default) AND the noise is
    below 0.15 N (3/4 of its range): one key alone gives it at most about 3/8 of its samples, the pair
    k_d and feedforward 3/4, the best of the pairs (by the Wilson lower bound)."""
    values = _values(study, 256, seed=3)
    kd, ff = "strategy.impedance.stiffness", "plant.force_feedforward"
    mid = next(d for d in study.vary if d.key == kd).value(0.5)
    held = np.array([1.0 if (v[kd] <= mid and v[ff] is True and v["sensor.noise_std_n"] < 0.15) else 0.0 for v in values])
    assert 0.0 < held.mean() < 0.5
    changes, frac, _, n, holds = counterfactual(study, values, held)
    assert holds and sorted(changes) == sorted([(kd, f"<= {mid:.4g}"), (ff, "= true")])
    assert frac == pytest.approx(0.75, abs=0.15)
    never = counterfactual(study, values, np.zeros(len(values)))
    assert never is not None and never[4] is False and never[1] == 0.0
    assert "no change of one or two open choices" in counterfactual_line(HEADLINE, "overshoot_pct", never)


def test_reading_groups_mark_the_base_scenario_s_reading(study):
    groups = reading_groups(study, _values(study, 16))
    marks = {(k, lab): at for k, lab, _, at in groups}
    assert marks[("plant.force_feedforward", "= false")] and not marks[("plant.force_feedforward", "= true")]
    assert marks[("strategy.fractional.ioa_form", '= "paper"')]
    for d in study.vary:  # exactly one reading of each key holds its default
        assert sum(at for k, _, _, at in groups if k == d.key) == 1, d.key


def test_fo_ic_s_lead_from_its_steady_state_error(study):
    """FO-IC leads on the peak over f_d in every sample; on the peak over its settled force only
    where the feedforward is on: elsewhere its lead is its steady-state error."""
    values = _values(study, 32)
    on = sum(v["plant.force_feedforward"] is True for v in values) / 32
    costs = []
    for v in values:
        ov = {s: 10.0 for s in NAMES} | {"fo-ic": 0.0}
        st = {s: 10.0 for s in NAMES} | {"fo-ic": 1.0 if v["plant.force_feedforward"] else 30.0}
        costs.append({"overshoot_pct": ov, "overshoot_settled_pct": st})
    text = steady_state_lead(study, values, costs)
    assert 0.2 < on < 0.8
    assert "in 100% of the 32 samples" in text and f"smallest peak over its settled force in {on:.0%}" in text
    assert f"in {1 - on:.0%} (of the samples; {1 - on:.0%} of its leads)" in text
    assert "`plant.force_feedforward` = false: 100%" in text


def test_the_default_runs_overshoot_claims_give_both_readings_side_by_side(tmp_path):
    """Section 1's claims (the default runs): the verdict is the paper's reading's; the measured
    figure has the peak over the settled force and its own verdict beside it."""
    from fuzzy_foaic.report.comparisons import OVERSHOOT_CLAIMS_42, _overshoot_claim
    from fuzzy_foaic.report.document import Report
    from fuzzy_foaic.report.sizes import SIZES

    ov = {"io-ic": 14.0, "io-aic": 90.0, "fuzzy-io-aic": 55.0, "fo-ic": 0.0, "fo-aic": 40.0, "fuzzy-fo-aic": 2.0}
    settled = {**ov, "fo-ic": 25.0, "io-ic": 40.0}
    res = {n: {"overshoot_pct": ov[n], "overshoot_settled_pct": settled[n]} for n in NAMES}
    rep = Report(tmp_path, SIZES["reduced"])
    text, judge, rule = next(c for c in OVERSHOOT_CLAIMS_42 if c[0] == "FO tools suppress vibration better than IO (lateral comparison)")
    _overshoot_claim(rep, "4.2 (constant)", text, judge, rule, res, NAMES)
    claim = rep.claims[0]
    assert claim.verdict == "holds"  # fo-ic 0 < io-ic 14, fo-aic 40 < 90, fuzzy-fo-aic 2 < 55
    assert claim.measured.startswith("peak over f_d: fo-ic 0.0 % vs io-ic 14.0 %")
    assert "peak over the settled force: fo-ic 25.0 % vs io-ic 40.0 %" in claim.measured
    assert claim.measured.endswith(": holds")
    res["fo-ic"]["overshoot_settled_pct"] = 60.0  # now fo-ic overshoots its settled force more than io-ic
    _overshoot_claim(rep, "4.2 (constant)", text, judge, rule, res, NAMES)
    assert rep.claims[1].verdict == "holds" and rep.claims[1].measured.endswith(": partly")
    res["fo-ic"]["overshoot_settled_pct"] = None
    _overshoot_claim(rep, "4.2 (constant)", text, judge, rule, res, NAMES)
    assert "n/a" in rep.claims[2].measured
