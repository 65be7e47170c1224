"""Which varied key decides a claim: named only when its total index's interval stands apart from the
runner-up's and is narrow, else "undecided" with the base sample that the observed variance says
would decide it (half-widths as 1/sqrt(N)); closed-form cases on constructed indices."""

from __future__ import annotations

import math

import pytest

from fuzzy_foaic.report.deciding_key import HALF_WIDTH, decide, decision_cell, needed_base_samples


def _idx(**keys: tuple[float, float]) -> dict:
    return {k: {"S1": 0.0, "S1_conf": 0.0, "ST": st, "ST_conf": hw} for k, (st, hw) in keys.items()}


def test_a_key_apart_from_the_runner_up_with_a_narrow_interval_decides():
    d = decide(_idx(a=(0.8, 0.05), b=(0.2, 0.05)), 256)
    assert d.decided and d.key == "a" and d.runner_up == "b" and d.needed == 256
    assert d.cell() == "`a` (ST 0.80 +- 0.05)"


def test_overlapping_intervals_need_the_size_at_which_they_part():
    """Gap 0.25, half-widths 0.0625 + 0.25: r = 1.25, N r^2 = 64 x 1.5625 = 100 -> 128."""
    d = decide(_idx(a=(0.75, 0.0625), b=(0.5, 0.25)), 64)
    assert not d.decided and d.needed == 128
    assert d.cell() == (
        "undecided: `a` (ST 0.75 +- 0.06), runner-up `b` (ST 0.50 +- 0.25); would need base sample 128 (this one: 64)"
    )
    assert needed_base_samples(64, 0.75, 0.0625, 0.5, 0.25) == 128
    assert d.why() == "its interval overlaps the runner-up's (`b`, ST 0.50 +- 0.25)"


def test_a_wide_top_interval_needs_the_size_at_which_it_narrows_below_a_tenth():
    """Apart (0.8 - 0.2 > 0.25) but half-width 0.2: r = 0.2 / 0.1 = 2, N r^2 = 1024."""
    assert needed_base_samples(256, 0.9, 0.2, 0.1, 0.05) == 1024
    assert decide(_idx(a=(0.9, 0.2), b=(0.1, 0.05)), 256).why() == "its half-width is 0.1 or more"
    assert needed_base_samples(16, 0.5, 0.3) == 256  # no runner-up: only the half-width, 16 x 9 = 144 -> 256


def test_a_half_width_of_exactly_a_tenth_or_touching_intervals_are_undecided():
    """The rule is strict: at the boundary (r = 1) the next power of two above N is needed."""
    assert not decide(_idx(a=(0.8, HALF_WIDTH), b=(0.2, 0.05)), 256).decided
    assert needed_base_samples(256, 0.8, HALF_WIDTH, 0.2, 0.05) == 512
    assert needed_base_samples(32, 0.75, 0.125, 0.5, 0.125) == 64  # intervals touch at 0.625


def test_equal_indices_are_not_decidable_from_this_variance():
    d = decide(_idx(a=(0.5, 0.01), b=(0.5, 0.01)), 64)
    assert not d.decided and d.needed is None
    assert d.cell().endswith("not decidable from this variance (the top two indices are equal)")
    assert d.why() == "the runner-up `b` has the same index"
    assert needed_base_samples(64, 0.5, math.nan, 0.4, 0.01) is None


def test_no_finite_index_gives_no_decision():
    assert decide(_idx(a=(math.nan, 0.0)), 64) is None and decide(None, 64) is None
    assert decision_cell({}, 64) == "n/a"
    with pytest.raises(ValueError, match="n = 0"):
        needed_base_samples(0, 0.5, 0.1)


@pytest.mark.parametrize(
    "n, top, second",
    [(32, (0.9, 0.35), (0.5, 0.3)), (64, (0.6, 0.15), (0.1, 0.1)), (256, (1.1, 0.7), (0.95, 0.6)), (16, (0.3, 0.02), (0.28, 0.01))],
)
def test_at_the_size_it_names_the_same_variance_decides_and_at_half_of_it_not(n, top, second):
    """Half-widths scaled as 1/sqrt(N) to the named N' part the intervals and narrow the top one
    below the limit; at N' / 2 (where that is above N) they do not. (Cases where N r^2 is not itself
    a power of two: there the intervals would just touch, which the strict rule calls undecided.)"""
    need = needed_base_samples(n, top[0], top[1], second[0], second[1])
    assert need > n and need & (need - 1) == 0

    def at(m: int):
        s = math.sqrt(n / m)
        return decide(_idx(a=(top[0], top[1] * s), b=(second[0], second[1] * s)), m)

    assert at(need).decided
    if need // 2 > n:
        assert not at(need // 2).decided
