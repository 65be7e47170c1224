"""The fuzzy update rate against scikit-fuzzy (the reference) and the paper's table."""

import numpy as np
import pytest
import skfuzzy as fuzz

from fuzzy_foaic.control.fuzzy import (
    CENTRES,
    LABELS,
    RULE_TABLE,
    FastFuzzyRule,
    FuzzyParams,
    FuzzySigma,
    build_skfuzzy_system,
    universe,
)

# Tab. 1 of the paper, copied as printed (row e_f, columns de_f NB..PB).
PAPER_TAB1 = """
NB NB NB NM PM NM NB NB
NM NB NB NM PM NM NB NB
NS NM NM NS PS NS NM NM
ZO NM ZO PM PB PM ZO NM
PS NM NM NS PS NS NM NM
PM NB NB NM PM NM NB NB
PB NB NB NM PM NM NB NB
"""


def test_rule_table_is_the_papers_table_1():
    rows = [line.split() for line in PAPER_TAB1.strip().splitlines()]
    assert [r[0] for r in rows] == list(LABELS)
    for i, row in enumerate(rows):
        for j, entry in enumerate(row[1:]):
            assert RULE_TABLE[i][j] == entry, (LABELS[i], LABELS[j])


def _reference_inputs(n_random=1000):
    rng = np.random.default_rng(42)
    pts = [tuple(p) for p in rng.uniform(-10.0, 10.0, size=(n_random, 2))]
    special = [-10.0, -20 / 3, -5.0, -10 / 3, -1e-9, 0.0, 1e-9, 10 / 3, 5.0, 20 / 3, 10.0]
    pts += [(a, b) for a in special[::2] for b in special[1::2]]
    pts += [(-10.0, -10.0), (10.0, 10.0), (-10.0, 10.0), (10.0, -10.0)]
    pts += [(15.0, 0.3), (-1e6, 2.0), (3.0, 1e6), (-12.0, -12.0), (10.5, -3.3)]  # out of range: clipped
    return pts


@pytest.mark.parametrize("subdivisions", [10, 3])
def test_fast_mamdani_agrees_with_scikit_fuzzy(subdivisions):
    # scikit-fuzzy's array path evaluates each input pair on its own (find_memberships_nd).
    pts = np.array(_reference_inputs())
    assert len(pts) >= 1000
    sim = build_skfuzzy_system("mamdani", subdivisions)
    sim.input["e_f"] = pts[:, 0]
    sim.input["de_f"] = pts[:, 1]
    sim.compute()
    reference = np.asarray(sim.output["sigma"])
    fast = FastFuzzyRule("mamdani", subdivisions)
    ours = np.array([fast(float(e), float(de)) for e, de in pts])
    assert np.max(np.abs(ours - reference)) <= 1e-9


def test_fast_mamdani_agrees_with_scikit_fuzzy_scalar_path():
    sim = build_skfuzzy_system("mamdani", 10)
    fast = FastFuzzyRule("mamdani", 10)
    for e, de in _reference_inputs(30):
        sim.input["e_f"] = e
        sim.input["de_f"] = de
        sim.compute()
        assert fast(e, de) == pytest.approx(sim.output["sigma"], abs=1e-9)


def test_fast_mamdani_agrees_on_a_coarse_universe():
    # On a coarse grid scikit-fuzzy bridges the envelope's crossing point with a
    # straight line; the fast evaluator must reproduce that, not the exact integral.
    pts = np.array(_reference_inputs(500))
    sim = build_skfuzzy_system("mamdani", 1)
    sim.input["e_f"] = pts[:, 0]
    sim.input["de_f"] = pts[:, 1]
    sim.compute()
    fast = FastFuzzyRule("mamdani", 1)
    ours = np.array([fast(float(e), float(de)) for e, de in pts])
    assert np.max(np.abs(ours - np.asarray(sim.output["sigma"]))) <= 1e-9


def test_weighted_centre_is_eq_22():
    # Independent evaluation of eq. (22) with scikit-fuzzy's membership functions.
    u = universe(10)
    mfs = [fuzz.trimf(u, [c - 10 / 3, c, c + 10 / 3]) for c in CENTRES]
    fast = FastFuzzyRule("weighted-centre")
    for e, de in _reference_inputs(300):
        ec, dc = np.clip(e, -10, 10), np.clip(de, -10, 10)
        a = [fuzz.interp_membership(u, mf, ec) for mf in mfs]
        b = [fuzz.interp_membership(u, mf, dc) for mf in mfs]
        num = sum(a[i] * b[j] * CENTRES[LABELS.index(RULE_TABLE[i][j])] for i in range(7) for j in range(7))
        den = sum(a[i] * b[j] for i in range(7) for j in range(7))
        assert fast(e, de) == pytest.approx(num / den, abs=1e-9)


def test_zero_error_gives_the_pb_centroid():
    # Only rule (ZO, ZO) -> PB fires, fully: the output set is the half triangle
    # on [20/3, 10], whose centroid is 10 - (10/3)/3.
    assert FastFuzzyRule()(0.0, 0.0) == pytest.approx(10 - 10 / 9, abs=1e-12)


@pytest.mark.parametrize("output_map, lo, hi", [("paper", -1.0, 1.0), ("affine", 0.0, 1.0)])
def test_output_maps(output_map, lo, hi):
    bound = 0.08
    src = FuzzySigma(FuzzyParams(output_map=output_map), bound=bound, period_s=0.004)
    sigmas = [src.sigma(float(e)) for e in np.random.default_rng(5).uniform(-30, 30, 500)]
    assert min(sigmas) >= lo * bound - 1e-15 and max(sigmas) <= hi * bound + 1e-15
    src.reset()
    s0 = src.sigma(0.0)
    star = 10 - 10 / 9
    expected = bound * star / 10 if output_map == "paper" else bound * (star + 10) / 20
    assert s0 == pytest.approx(expected, rel=1e-12)


def test_input_gains_scale_and_clip():
    p = FuzzyParams(error_range_n=4.0, rate_range_n_per_s=100.0)
    src = FuzzySigma(p, bound=1.0, period_s=0.01)
    fast = FastFuzzyRule()
    src.sigma(1.0)  # e_f = 1 N -> 2.5 on the universe, no rate yet
    assert src.sigma_star == pytest.approx(fast(2.5, 0.0), abs=1e-12)
    src.sigma(1.5)  # de_f = 50 N/s -> 5
    assert src.sigma_star == pytest.approx(fast(3.75, 5.0), abs=1e-12)
    src.sigma(100.0)  # far out of range on both inputs: clipped to the edge
    assert src.sigma_star == pytest.approx(fast(10.0, 10.0), abs=1e-12)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"error_range_n": 0.0}, "error_range_n"),
        ({"rate_range_n_per_s": -1.0}, "rate_range_n_per_s"),
        ({"output_map": "linear"}, "output_map"),
        ({"inference": "sugeno"}, "inference"),
        ({"universe_subdivisions": 0}, "universe_subdivisions"),
    ],
)
def test_bad_fuzzy_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        FuzzyParams(**kwargs)
