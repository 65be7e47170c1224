"""The report's opening, "The answer", on constructed inputs: the headline's share with its Wilson
interval, who is first instead and by how much (the median paired gap over the samples in which
both runs finished), and what decides it, or why nothing is named."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzy_foaic.report.answer import ReadingAnswer, StudyAnswer, answer_section, first_instead, median_gap
from fuzzy_foaic.report.deciding_key import decide
from fuzzy_foaic.study.stats import wilson_interval


def _first(**p: float) -> dict:
    return {s: {"p": v, "ci": list(wilson_interval(v * 10, 10))} for s, v in p.items()}


def _costs(fuzzy: list[float], other: list[float], reading: str = "overshoot_pct") -> list[dict]:
    return [{reading: {"fuzzy-fo-aic": a, "fo-ic": b}} for a, b in zip(fuzzy, other)]


def test_the_gap_is_the_median_of_the_paired_differences_where_both_runs_finished():
    costs = _costs([5.0, 7.0, 9.0, math.inf, 20.0], [1.0, 1.0, 2.0, 0.0, math.inf])
    median, (lo, hi), n = median_gap(costs, "overshoot_pct", "fuzzy-fo-aic", "fo-ic")
    assert n == 3 and median == 6.0  # differences 4, 6, 7; the failed samples left out
    assert 4.0 <= lo <= median <= hi <= 7.0
    assert median_gap(_costs([math.inf], [1.0]), "overshoot_pct", "fuzzy-fo-aic", "fo-ic") is None
    one = median_gap(_costs([3.0], [1.0]), "overshoot_pct", "fuzzy-fo-aic", "fo-ic")
    assert one[0] == 2.0 and all(math.isnan(v) for v in one[1])


def test_first_instead_is_the_largest_p_first_other_than_fuzzy_fo_aic():
    assert first_instead(_first(**{"io-ic": 0.1, "fo-ic": 0.5, "fuzzy-fo-aic": 0.4})) == "fo-ic"
    assert first_instead(_first(**{"io-ic": 0.2, "fo-ic": 0.2, "fuzzy-fo-aic": 0.6})) == "io-ic"  # equals: the first


def _reading(reading, holds, first, decision, design_holds=0.5, key_readings=()):
    costs = _costs([5.0, 7.0, 9.0], [1.0, 1.0, 2.0], reading)
    gap = median_gap(costs, reading, "fuzzy-fo-aic", first_instead(first))
    return ReadingAnswer(reading, holds, 512, first, gap, decision, design_holds, key_readings)


def test_the_answer_names_a_decided_key_with_its_most_and_least_favourable_reading():
    decided = decide({"plant.approach": {"ST": 0.6, "ST_conf": 0.04}, "plant.kp": {"ST": 0.2, "ST_conf": 0.03}}, 256)
    rows = (('= "ramp"', 0.3, (0.25, 0.36), 256), ('= "step"', 0.01, (0.0, 0.03), 256))
    first = _first(**{"fo-ic": 0.7, "io-ic": 0.2, "fuzzy-fo-aic": 0.1})
    paper = _reading("overshoot_pct", 62, first, decided, key_readings=rows)
    undecided = decide({"a": {"ST": 0.75, "ST_conf": 0.0625}, "b": {"ST": 0.5, "ST_conf": 0.25}}, 64)
    settled = _reading("overshoot_settled_pct", 300, _first(**{"fo-ic": 0.3, "fuzzy-fo-aic": 0.6}), undecided)
    text = answer_section([StudyAnswer("the 1-DOF case", (paper, settled))])
    assert text.startswith("## The answer\n")
    lo, hi = wilson_interval(62, 512)
    line = next(ln for ln in text.splitlines() if ln.startswith("- On the 1-DOF case, the headline holds in 12%"))
    assert f"holds in 12% [{lo:.0%}, {hi:.0%}] of its 512 independent samples." in line
    assert "First instead: `fo-ic`, first in 70% [" in line and "Fuzzy-FO-AIC: 10%" in line
    assert "minus `fo-ic`'s: median +6.0 percentage points of f_d [" in line
    assert line.endswith(
        'What decides it: `plant.approach` (total Sobol index of the outcome ST 0.60 +- 0.04): with `plant.approach` '
        '= "ramp" it holds in 30% [25%, 36%] of 256 samples, with = "step" in 1% [0%, 3%] of 256.'
    )
    settled_line = text.split("**Under the peak over the settled force**", 1)[1]
    assert "Fuzzy-FO-AIC is first most often, in 60% [" in settled_line and "next: `fo-ic`, 30% [" in settled_line
    assert "percentage points of the settled force" in settled_line
    assert "but its interval overlaps the runner-up's (`b`, ST 0.50 +- 0.25): would need base sample 128 (this one: 64)." in settled_line


@pytest.mark.parametrize("design_holds, says", [(0.0, "it holds in none of the design's samples"),
                                                (1.0, "it holds in all of the design's samples"),
                                                (0.25, "not measured: the outcome is the same in every independent sample")])  # fmt: skip
def test_without_indices_the_answer_says_why_nothing_decides(design_holds, says):
    first = _first(**{"fo-ic": 0.5, "fuzzy-fo-aic": 0.5})
    a = _reading("overshoot_pct", 0, first, None, design_holds)
    b = _reading("overshoot_settled_pct", 0, first, None, design_holds)
    text = answer_section([StudyAnswer("the PUMA 560", (a, b))])
    assert text.count(says) == 2
    assert text.count("Fuzzy-FO-AIC and `fo-ic` share first place, each first in 50% [") == 2
    assert np.isfinite(a.gap[0])
