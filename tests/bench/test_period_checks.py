"""The period's checks (``bench.stops.period_checks``): one function over lanes that gives each
world, alone (scalars) or among many (arrays), the same verdict and counters."""

import math

import numpy as np

from fuzzy_foaic.bench.stops import checks_rows, period_checks

PERIOD = 0.004
LIMITS = (200.0, 0.05, 0.1 + 1e-12, 0.5 + 1e-12)  # force [N], excursion [m], one break [s], all breaks [s]


def _lanes(seed, n=400):
    rng = np.random.default_rng(seed)
    f = rng.choice([-5.0, 0.0, 10.0, 250.0, -250.0, math.inf, math.nan], size=n)
    u = rng.choice([0.0, 1e-3, math.nan, -math.inf], size=n, p=[0.7, 0.2, 0.05, 0.05])
    x = rng.choice([0.0, 0.01, -0.06, 0.07], size=n)
    reset = rng.random(n) < 0.05
    tracking = rng.random(n) < 0.7
    lost = rng.integers(0, 30, size=n)
    total = lost + rng.integers(0, 130, size=n)
    return f, u, x, reset, tracking, lost, total


def test_each_lane_gets_the_verdict_and_counters_it_gets_alone():
    lanes = _lanes(seed=4)
    stop, lost, total = period_checks(*lanes, PERIOD, *LIMITS)
    for j in range(len(stop)):
        one = period_checks(*(float(a[j]) if a.dtype.kind == "f" else a[j].item() for a in lanes), PERIOD, *LIMITS)
        assert (bool(one[0]), int(one[1]), int(one[2])) == (bool(stop[j]), int(lost[j]), int(total[j]))


def test_the_compiled_loop_over_worlds_gives_each_world_its_scalar_verdict_and_counters():
    f, u, x, reset, tracking, lost, total = _lanes(seed=9)
    n = len(f)
    alive = np.random.default_rng(3).permutation(2 * n)[:n]  # the batch's worlds in any order, some absent
    lost_all, total_all = np.zeros(2 * n, dtype=np.int64), np.zeros(2 * n, dtype=np.int64)
    lost_all[alive], total_all[alive] = lost, total
    limits = [np.full(2 * n, v) for v in LIMITS]
    stop = np.empty(n, dtype=bool)
    checks_rows(alive, f, u, x, reset, tracking, lost_all, total_all, PERIOD, *limits, stop)
    for i, j in enumerate(alive.tolist()):
        one = period_checks(float(f[i]), float(u[i]), float(x[i]), bool(reset[i]), bool(tracking[i]), int(lost[i]),
                            int(total[i]), PERIOD, *LIMITS)  # fmt: skip
        assert (bool(stop[i]), int(lost_all[j]), int(total_all[j])) == (bool(one[0]), int(one[1]), int(one[2]))
    absent = np.setdiff1d(np.arange(2 * n), alive)
    assert not lost_all[absent].any() and not total_all[absent].any()  # the others' counters untouched


def test_each_rule_stops_a_world_and_only_its_own():
    def check(f=10.0, u=0.0, x=0.0, reset=False, tracking=True, lost=0, total=0):
        return period_checks(f, u, x, reset, tracking, lost, total, PERIOD, *LIMITS)

    assert not check()[0]
    assert check(f=math.nan)[0] and check(u=math.inf)[0] and check(reset=True)[0]
    assert check(f=200.1)[0] and not check(f=200.0)[0]  # beyond plant.force_limit_n, not at it
    assert check(x=-0.051)[0] and not check(x=0.05)[0]
    # out of contact: 25 periods (0.1 s) in one break are allowed, the 26th stops
    assert check(f=0.0, lost=24, total=24)[1:] == (25, 25) and not check(f=0.0, lost=24, total=24)[0]
    assert check(f=0.0, lost=25, total=25)[0]
    assert check(f=0.0, lost=0, total=125)[0] and not check(f=0.0, lost=0, total=124)[0]  # 125 periods (0.5 s) in all
    # contact again: the break ends, the total stays; before the tracking stage nothing counts
    assert check(f=1.0, lost=24, total=40)[1:] == (0, 40)
    assert check(f=0.0, tracking=False, lost=3, total=40)[1:] == (0, 40) and not check(f=-1.0, tracking=False)[0]


def test_a_laws_values_are_tabulated_once_while_some_world_follows_it_and_its_row_is_reused_after():
    from fuzzy_foaic.bench.period_rows import LawRows, law_table

    calls = []

    def law(scale):
        def value(t):
            calls.append(scale)
            return scale * math.sin(t)

        return value

    rows = LawRows(worlds=3, steps=5, period_s=PERIOD)
    for j, scale in enumerate((1.0, 2.0, 1.0)):
        rows.assign(j, scale, law(scale))
    assert calls.count(1.0) == 5 and calls.count(2.0) == 5  # the shared law once
    for j, scale in enumerate((1.0, 2.0, 1.0)):
        assert np.array_equal(rows.table[rows.of[j]], law_table(law(scale), 5, PERIOD))
    rows.assign(1, 3.0, law(3.0))  # world 1's next run: its old law's row is free, and taken
    assert rows.table.shape[0] == 2 and np.array_equal(rows.table[rows.of[1]], law_table(law(3.0), 5, PERIOD))
    rows.assign(0, 3.0, law(3.0))  # an equal law: its row, not computed again
    assert rows.of[0] == rows.of[1] and calls.count(3.0) == 10  # (5 for the row, 5 for the comparisons above)
    assert np.array_equal(rows.table[rows.of[2]], law_table(law(1.0), 5, PERIOD))  # world 2 keeps its row
