"""Fuzzy update rate sigma, section 3.3.2 of the paper.

Inputs ``e_f = f_e - f_d`` [N] and its rate ``de_f`` [N/s], scaled by the
quantisation gains ``K_e = 10 / X_e`` and ``K_de = 10 / X_de`` and clipped to the
universe ``[-10, 10]``; seven triangular sets NB..PB, the same for inputs and
output; the 49 rules of Tab. 1; output ``sigma*`` in ``[-10, 10]`` mapped to
``sigma`` by eq. (23)-(24) (``paper``: ``sigma = B/10 sigma*``) or affinely onto
``[0, B]`` (``affine``).

Two inferences:

* ``mamdani`` (the paper's text): min for AND, max aggregation, centroid. The
  reference is scikit-fuzzy's ``ControlSystemSimulation`` (:func:`build_skfuzzy_system`);
  :class:`FastFuzzyRule` computes the same number in closed form, fast enough for
  the 4 ms loop. scikit-fuzzy samples the output universe on a grid, adds the
  points where each consequent meets its own cut level, and integrates the
  piecewise-linear interpolant exactly; the fast evaluator reproduces exactly
  that interpolant (the grid must hold every set's vertex: ``6 n + 1`` points).
* ``weighted-centre``: eq. (22), product AND and the rule-weighted mean of the
  consequents' centres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._check import check_choice, check_int, check_range
from .params import Validated, param
from .sigma import SigmaSource

LABELS = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
UNIVERSE_HALF_WIDTH = 10.0
_SPACING = 2.0 * UNIVERSE_HALF_WIDTH / 6.0  # distance between neighbouring set centres
CENTRES = tuple(-UNIVERSE_HALF_WIDTH + i * _SPACING for i in range(7))

# Tab. 1: row e_f, column de_f (both NB..PB), entry sigma*.
RULE_TABLE: tuple[tuple[str, ...], ...] = (
    ("NB", "NB", "NM", "PM", "NM", "NB", "NB"),
    ("NB", "NB", "NM", "PM", "NM", "NB", "NB"),
    ("NM", "NM", "NS", "PS", "NS", "NM", "NM"),
    ("NM", "ZO", "PM", "PB", "PM", "ZO", "NM"),
    ("NM", "NM", "NS", "PS", "NS", "NM", "NM"),
    ("NB", "NB", "NM", "PM", "NM", "NB", "NB"),
    ("NB", "NB", "NM", "PM", "NM", "NB", "NB"),
)
_RULE_INDEX = tuple(tuple(LABELS.index(c) for c in row) for row in RULE_TABLE)

INFERENCES = ("mamdani", "weighted-centre")
OUTPUT_MAPS = ("paper", "affine")


def universe(subdivisions: int) -> np.ndarray:
    """The sampled universe ``[-10, 10]`` with ``6 n + 1`` points (every set vertex on it)."""
    check_int("universe_subdivisions", subdivisions, 1)
    return np.linspace(-UNIVERSE_HALF_WIDTH, UNIVERSE_HALF_WIDTH, 6 * subdivisions + 1)


def _memberships(x: float) -> tuple[int, float, float]:
    """Index ``i`` and the grades of sets ``i`` and ``i+1`` at ``x`` (clipped to the universe)."""
    if x <= -UNIVERSE_HALF_WIDTH:
        return 0, 1.0, 0.0
    if x >= UNIVERSE_HALF_WIDTH:
        return 5, 0.0, 1.0
    t = (x + UNIVERSE_HALF_WIDTH) / _SPACING
    i = min(int(t), 5)
    f = t - i
    return i, 1.0 - f, f


class FastFuzzyRule:
    """Closed-form evaluator of the Tab. 1 system: ``sigma*`` from scaled inputs.

    Args:
        inference: ``"mamdani"`` or ``"weighted-centre"``.
        universe_subdivisions: ``n``; the output universe has ``6 n + 1`` points,
            as in :func:`build_skfuzzy_system` (only Mamdani uses it).
    """

    def __init__(self, inference: str = "mamdani", universe_subdivisions: int = 10) -> None:
        check_choice("inference", inference, INFERENCES)
        check_int("universe_subdivisions", universe_subdivisions, 1)
        self.inference = inference
        self.subdivisions = universe_subdivisions
        self.evaluate = self._mamdani if inference == "mamdani" else self._weighted_centre

    def __call__(self, e: float, de: float) -> float:
        """``sigma*`` in ``[-10, 10]`` for scaled inputs ``e = K_e e_f``, ``de = K_de de_f``."""
        return self.evaluate(e, de)

    def rule_strengths(self, e: float, de: float) -> list[float]:
        """Activation of each output set (max over its rules of min of the antecedents)."""
        i, a0, a1 = _memberships(e)
        j, b0, b1 = _memberships(de)
        w = [0.0] * 7
        for row, ma in ((_RULE_INDEX[i], a0), (_RULE_INDEX[i + 1], a1)):
            if ma > 0.0:
                s = ma if ma < b0 else b0
                k = row[j]
                if s > w[k]:
                    w[k] = s
                s = ma if ma < b1 else b1
                k = row[j + 1]
                if s > w[k]:
                    w[k] = s
        return w

    def _weighted_centre(self, e: float, de: float) -> float:
        i, a0, a1 = _memberships(e)
        j, b0, b1 = _memberships(de)
        num = 0.0
        den = 0.0
        for ie, ma in ((i, a0), (i + 1, a1)):
            row = _RULE_INDEX[ie]
            for jd, mb in ((j, b0), (j + 1, b1)):
                p = ma * mb
                num += p * CENTRES[row[jd]]
                den += p
        return num / den

    def _mamdani(self, e: float, de: float) -> float:
        # Hot path of the 4 ms loop: _interval_integrals inlined (same algebra).
        w = self.rule_strengths(e, de)
        n = self.subdivisions
        area = 0.0
        moment = 0.0
        a = w[0]
        for q in range(6):
            b = w[q + 1]  # a: the falling set on [c_q, c_{q+1}], b: the rising one
            if a == 0.0:
                if b != 0.0:  # only the rising set: no crossing inside
                    a_t = b - 0.5 * b * b
                    m_t = 0.5 * b - b * b * b / 6.0
                    area += a_t
                    moment += CENTRES[q] * a_t + _SPACING * m_t
            elif b == 0.0:  # only the falling set: no crossing inside
                c = 1.0 - a
                a_t = a - 0.5 * a * a
                m_t = 0.5 * a * c * c + 1.0 / 6.0 - c * c * (0.5 - c / 3.0)
                area += a_t
                moment += CENTRES[q] * a_t + _SPACING * m_t
            else:
                a_t, m_t = _interval_integrals(a, b, n)
                area += a_t
                moment += CENTRES[q] * a_t + _SPACING * m_t
            a = b
        return moment / area


def _interval_integrals(a: float, b: float, n: int) -> tuple[float, float]:
    """``int f dt`` and ``int t f dt`` on ``t in [0, 1]`` as scikit-fuzzy integrates them.

    ``f(t) = max(g1, g2)`` with ``g1 = min(a, 1 - t)`` (the set on the left,
    clipped at its activation ``a``) and ``g2 = min(b, t)`` (the set on the
    right, clipped at ``b``) is the aggregate between two neighbouring set
    centres (``t = 0`` at the left one). ``g1 - g2`` is non-increasing, so the
    envelope switches once, at ``t*``: ``1/2`` if ``a, b >= 1/2``, ``a`` if
    ``a <= b``, else ``1 - b``. Its other kinks, ``1 - a`` and ``b``, are
    scikit-fuzzy's own cut points. scikit-fuzzy integrates the linear
    interpolant on its grid ``{i/n}`` plus those cuts: when ``t*`` is on
    neither, the cell around it is bridged by a straight line, and so here.
    """
    if a >= 0.5 and b >= 0.5:
        ts = 0.5
    elif a <= b:
        ts = a
    else:
        ts = 1.0 - b
    # exact integrals of g1 on [0, ts] and g2 on [ts, 1]
    ca = 1.0 - a
    if ts <= ca:
        area = a * ts
        moment = 0.5 * a * ts * ts
    else:
        area = a * ca + 0.5 * (a * a - (1.0 - ts) ** 2)
        moment = 0.5 * a * ca * ca + (0.5 * ts * ts - ts**3 / 3.0) - (0.5 * ca * ca - ca**3 / 3.0)
    if ts >= b:
        area += b * (1.0 - ts)
        moment += 0.5 * b * (1.0 - ts * ts)
    else:
        area += 0.5 * (b * b - ts * ts) + b * (1.0 - b)
        moment += (b**3 - ts**3) / 3.0 + 0.5 * b * (1.0 - b * b)
    if ts <= 0.0 or ts >= 1.0:
        return area, moment
    g = ts * n
    lo = math.floor(g)
    if g - lo <= 1e-9 or lo + 1 - g <= 1e-9 or (a > 0.0 and abs(ts - ca) <= 1e-12) or (b > 0.0 and abs(ts - b) <= 1e-12):
        return area, moment  # t* is a grid or cut point: nothing is bridged
    lo = lo / n
    hi = (math.floor(g) + 1) / n
    if a > 0.0:
        if lo < ca < ts:
            lo = ca
        elif ts < ca < hi:
            hi = ca
    if b > 0.0:
        if lo < b < ts:
            lo = b
        elif ts < b < hi:
            hi = b
    f_lo = _aggregate(a, b, lo)
    f_hi = _aggregate(a, b, hi)
    f_s = _aggregate(a, b, ts)
    # straight line over [lo, hi] minus the two exact pieces
    area += 0.5 * ((hi - lo) * (f_lo + f_hi) - (ts - lo) * (f_lo + f_s) - (hi - ts) * (f_s + f_hi))
    moment += (
        (hi - lo) * (f_lo * (2.0 * lo + hi) + f_hi * (lo + 2.0 * hi))
        - (ts - lo) * (f_lo * (2.0 * lo + ts) + f_s * (lo + 2.0 * ts))
        - (hi - ts) * (f_s * (2.0 * ts + hi) + f_hi * (ts + 2.0 * hi))
    ) / 6.0
    return area, moment


def _aggregate(a: float, b: float, t: float) -> float:
    fall = 1.0 - t
    x = a if a < fall else fall
    y = b if b < t else t
    return x if x > y else y


def build_skfuzzy_system(inference: str = "mamdani", universe_subdivisions: int = 10):
    """The same system in scikit-fuzzy (the reference); returns a ``ControlSystemSimulation``.

    Inputs are named ``e_f`` and ``de_f`` (already scaled to the universe), the
    output ``sigma``. Only ``mamdani`` exists in scikit-fuzzy's control API.
    """
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    check_choice("inference", inference, ("mamdani",))
    u = universe(universe_subdivisions)
    e = ctrl.Antecedent(u, "e_f")
    de = ctrl.Antecedent(u, "de_f")
    out = ctrl.Consequent(u, "sigma", defuzzify_method="centroid")
    for var in (e, de, out):
        for label, c in zip(LABELS, CENTRES):
            mf = fuzz.trimf(u, [c - _SPACING, c, c + _SPACING])
            # Sampling leaves float noise (~1e-16) where a set is exactly 0 or 1;
            # scikit-fuzzy would take that noise for activations and cut levels.
            mf[mf < 1e-12] = 0.0
            mf[mf > 1.0 - 1e-12] = 1.0
            var[label] = mf
    rules = [
        ctrl.Rule(e[LABELS[i]] & de[LABELS[j]], out[RULE_TABLE[i][j]]) for i in range(7) for j in range(7)
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


UNIVERSE_SUBDIVISIONS_MAX = 1000
"""Largest ``n`` of the sampled output universe (``6 n + 1`` points)."""


@dataclass(frozen=True)
class FuzzyParams(Validated):
    """Parameters of the fuzzy sigma source (section 3.3.2)."""

    error_range_n: float = param(10.0, unit="N", low=0.0, high=1e5, search=(1.0, 50.0, "log"),
                                 doc="X_e: |e_f| = X_e maps to the universe edge (K_e = 10 / X_e)")
    rate_range_n_per_s: float = param(500.0, unit="N/s", low=0.0, high=1e7, search=(20.0, 5000.0, "log"),
                                      doc="X_de: |de_f| = X_de maps to the universe edge (K_de = 10 / X_de)")
    output_map: str = param("paper", choices=OUTPUT_MAPS,
                            doc="paper: sigma = B/10 sigma* in [-B, B] (eq. 23-24); affine: [-10, 10] -> [0, B]")
    inference: str = param("mamdani", choices=INFERENCES,
                           doc="mamdani (min-max, centroid) or weighted-centre (eq. 22)")
    universe_subdivisions: int = param(10, low=1, high=UNIVERSE_SUBDIVISIONS_MAX,
                                       doc="n: the sampled universe has 6 n + 1 points (scikit-fuzzy's grid)")


class FuzzySigma(SigmaSource):
    """Fuzzy update rate: ``sigma_k = map(sigma*(K_e e_f, K_de de_f))``, ``de_f`` by backward difference.

    Args:
        params: :class:`FuzzyParams`.
        bound: ``B_sigma``, the stability bound the output is scaled to (eq. 23).
        period_s: sample period ``T`` [s] for the rate ``de_f = (e_f,k - e_f,k-1) / T``.
    """

    def __init__(self, params: FuzzyParams, bound: float, period_s: float) -> None:
        check_range("sigma_bound", bound, 0.0)
        check_range("period_s", period_s, 0.0)
        self.params = params
        self.bound = float(bound)
        self.period_s = period_s
        self.rule = FastFuzzyRule(params.inference, params.universe_subdivisions)
        self._k_e = UNIVERSE_HALF_WIDTH / params.error_range_n
        self._k_de = UNIVERSE_HALF_WIDTH / params.rate_range_n_per_s
        if params.output_map == "paper":
            self._scale, self._offset = bound / UNIVERSE_HALF_WIDTH, 0.0
        else:
            self._scale, self._offset = bound / (2.0 * UNIVERSE_HALF_WIDTH), bound / 2.0
        self.reset()

    def sigma(self, e_f: float) -> float:
        de_f = 0.0 if self._e_prev is None else (e_f - self._e_prev) / self.period_s
        self._e_prev = e_f
        self.sigma_star = self.rule.evaluate(self._k_e * e_f, self._k_de * de_f)
        return self._scale * self.sigma_star + self._offset

    def reset(self) -> None:
        self._e_prev: float | None = None
        self.sigma_star = 0.0
