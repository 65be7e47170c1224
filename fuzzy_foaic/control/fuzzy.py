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

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .._check import check_choice, check_int, check_range
from . import lanes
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


def _memberships(x: float, ops=lanes.FLOAT_OPS) -> tuple[int, float, float]:
    """Index ``i`` and the grades of sets ``i`` and ``i+1`` at ``x`` (clipped to the universe);
    with ``ops = lanes.LANE_OPS`` and an array ``x``, one of each per lane.

    The universe's edges fall on exact numbers: ``(10 + 10) / S`` is ``6.0`` and ``(-10 + 10) / S``
    ``0.0``, so a clipped ``x`` gives the edge sets' grades ``0`` and ``1`` exactly."""
    x = ops.clip(x, -UNIVERSE_HALF_WIDTH, UNIVERSE_HALF_WIDTH)
    t = (x + UNIVERSE_HALF_WIDTH) / _SPACING
    i = ops.less(ops.floor(t), 5)
    f = t - i
    return i, 1.0 - f, f


def _strengths(a0, a1, b0, b1, cell, lanes_: int | None = None, ops=lanes.FLOAT_OPS):
    """Activation of each output set from the grades of the cell's four rules (max of their mins):
    a list of 7 for one world, a (7, lanes) array for a batch."""
    less, more = ops.less, ops.more
    k00, k01, k10, k11 = ops.cells(_CELL_RULES, cell)  # the four rules' consequents
    w = lanes.slots(7, lanes_)
    w[k00] = less(a0, b0)
    w[k01] = more(w[k01], less(a0, b1))
    w[k10] = more(w[k10], less(a1, b0))
    w[k11] = more(w[k11], less(a1, b1))
    return w


class _Cell(NamedTuple):
    """What the evaluators precompute for the input cell ``[c_i, c_{i+1}] x [c_j, c_{j+1}]``.

    Only the four rules ``(i, j), (i, j+1), (i+1, j), (i+1, j+1)`` can fire in a
    cell; ``k00, k01, k10, k11`` are their consequents (output-set indices).
    ``centres`` are those sets' centres (weighted centre); ``interior`` the
    distinct consequents other than NB and PB, each with its centre;
    ``has_nb``/``has_pb`` whether NB (0) / PB (6) is among them; ``pairs`` the
    neighbouring consequents ``(q, q+1)``, each as ``(q, c_q, (c_q + c_{q+1}) / 2)``.
    """

    k00: int
    k01: int
    k10: int
    k11: int
    centres: tuple[float, float, float, float]
    interior: tuple[tuple[int, float], ...]
    has_nb: bool
    has_pb: bool
    pairs: tuple[tuple[int, float, float], ...]


def _cell(i: int, j: int) -> _Cell:
    ks = (_RULE_INDEX[i][j], _RULE_INDEX[i][j + 1], _RULE_INDEX[i + 1][j], _RULE_INDEX[i + 1][j + 1])
    active = sorted(set(ks))
    return _Cell(
        *ks,
        centres=tuple(CENTRES[k] for k in ks),
        interior=tuple((k, CENTRES[k]) for k in active if 0 < k < 6),
        has_nb=0 in active,
        has_pb=6 in active,
        pairs=tuple((q, CENTRES[q], CENTRES[q] + 0.5 * _SPACING) for q in active if q + 1 in active),
    )


LANE_FORM_MIN = 40
"""From this many lanes on, a batch evaluates the fuzzy kernels as array operations (below, lane by
lane through one world's form, the same numbers). Measured in the whole batched engine (PUMA 560,
Fuzzy-FO-AIC, 2-core machine, the two forms interleaved): the array form 1-10 % faster per world
and period at 40, 48 and 64 worlds, about even at 32. (On inputs spread over the whole input plane, where
a step activates more sets, the evaluator alone breaks even nearer 96 lanes.)"""

_CELLS = tuple(_cell(i, j) for i in range(6) for j in range(6))  # cell (i, j) at 6 i + j
_CELL_RULES = tuple(c[:4] for c in _CELLS)
_CELL_DOMAINS = tuple(
    (tuple(k for k, _ in c.interior), c.has_nb, c.has_pb, tuple(q for q, _, _ in c.pairs)) for c in _CELLS
)
"""Per cell the sets and pairs that can be active: ``(interior sets, NB, PB, pairs' q)``."""
_ALL = ((1, 2, 3, 4, 5), True, True, (0, 1, 2, 3, 4, 5))
"""The same for lanes in any cell: every set and pair (a lane they do not touch adds zeros)."""
"""Per cell the consequents of its four rules ``(k00, k01, k10, k11)``."""
_CELL_CENTRES = tuple(c.centres for c in _CELLS)
_PAIR_MIDS = tuple(CENTRES[q] + 0.5 * _SPACING for q in range(6))
"""Mid-point between the centres of sets ``q`` and ``q + 1``."""


class FastFuzzyRule:
    """Closed-form evaluator of the Tab. 1 system: ``sigma*`` from scaled inputs.

    Args:
        inference: ``"mamdani"`` or ``"weighted-centre"``.
        universe_subdivisions: ``n``; the output universe has ``6 n + 1`` points,
            as in :func:`build_skfuzzy_system` (only Mamdani uses it). An array of one ``n``
            per world makes the evaluator of a batch (one inference), called with arrays.

    The kernels are written once over ``ops`` (:mod:`~fuzzy_foaic.control.lanes`): plain Python
    for one world, NumPy's operations for lanes.
    """

    def __init__(self, inference: str = "mamdani", universe_subdivisions: int = 10) -> None:
        inference = lanes.one("inference", inference)
        check_choice("inference", inference, INFERENCES)
        lanes.check_int("universe_subdivisions", universe_subdivisions, 1)
        self.inference = inference
        self.subdivisions = universe_subdivisions
        self.lanes = lanes.count(universe_subdivisions)
        kernel = self._mamdani if inference == "mamdani" else self._weighted_centre
        if self.lanes is None:
            self._ops = lanes.FLOAT_OPS
            self.evaluate = kernel
        elif self.lanes >= LANE_FORM_MIN:
            self._ops = lanes.LANE_OPS
            self.evaluate = kernel
        else:
            self._ops = lanes.LANE_OPS
            self._rules = [FastFuzzyRule(inference, n) for n in universe_subdivisions.tolist()]
            self.evaluate = self._lane_by_lane

    def _lane_by_lane(self, e, de):
        """A small batch: each lane through one world's form (the same kernel, and the same
        numbers as the lane form: a few hundred NumPy calls a step cost more below
        :data:`LANE_FORM_MIN` lanes)."""
        return np.array([rule.evaluate(a, b) for rule, a, b in zip(self._rules, e.tolist(), np.broadcast_to(de, e.shape).tolist())])

    def __call__(self, e: float, de: float) -> float:
        """``sigma*`` in ``[-10, 10]`` for scaled inputs ``e = K_e e_f``, ``de = K_de de_f``."""
        return self.evaluate(e, de)

    def rule_strengths(self, e: float, de: float) -> list[float]:
        """Activation of each output set (max over its rules of min of the antecedents)."""
        ops = self._ops
        i, a0, a1 = _memberships(e, ops)
        j, b0, b1 = _memberships(de, ops)
        return _strengths(a0, a1, b0, b1, 6 * i + j, self.lanes, ops)

    def _weighted_centre(self, e: float, de: float) -> float:
        """Eq. (22): ``sum_r p_r c_r / sum_r p_r`` over the cell's four rules, ``p_r`` the product of their grades."""
        ops = self._ops
        i, a0, a1 = _memberships(e, ops)
        j, b0, b1 = _memberships(de, ops)
        c00, c01, c10, c11 = ops.take(_CELL_CENTRES, 6 * i + j)
        p00 = a0 * b0
        p01 = a0 * b1
        p10 = a1 * b0
        p11 = a1 * b1
        return (p00 * c00 + p01 * c01 + p10 * c10 + p11 * c11) / (p00 + p01 + p10 + p11)

    def _mamdani(self, e: float, de: float) -> float:
        """Centroid of the max of the clipped consequents, as scikit-fuzzy integrates it.

        With ``t in [0, 1]`` the position between two neighbouring centres
        ``c_q`` and ``c_{q+1}``, the aggregate there is ``max(g1, g2)``,
        ``g1 = min(a, 1 - t)`` (set ``q`` clipped at its activation ``a``),
        ``g2 = min(b, t)`` (set ``q+1`` clipped at ``b``). Since
        ``max(g1, g2) = g1 + g2 - min(g1, g2)``, the exact integrals are the sum
        over the active sets of their whole clipped triangles, minus, for each
        pair of active neighbours, the integral of their overlap
        ``min(a, b, t, 1 - t)``:

        * set ``k`` clipped at ``x``: area ``x (2 - x)``, first moment
          ``c_k x (2 - x)`` (symmetric); NB and PB keep only their inner half:
          area ``x - x^2 / 2``, moment ``c_k (x - x^2 / 2) + S mu(x)`` for NB,
          ``- S mu(x)`` for PB, with ``mu(x) = int t min(x, 1 - t) dt
          = x/2 - x^2/2 + x^3/6`` and ``S`` the spacing of the centres;
        * overlap with ``m = min(a, b, 1/2)``: area ``m - m^2``, moment that
          times the mid-point ``(c_q + c_{q+1}) / 2`` (symmetric).

        Areas are in units of ``t`` (``S`` cancels in the centroid), moments in
        units of ``t`` times the output's.

        ``g1 - g2`` is non-increasing, so the envelope switches once, at
        ``t*``: ``1/2`` if ``a, b >= 1/2``, ``a`` if ``a <= b``, else ``1 - b``.
        Its other kinks, ``1 - a`` and ``b``, are scikit-fuzzy's own cut points
        and its grid is ``{i / n}``, so scikit-fuzzy's interpolant is exact
        except when ``t*`` is on neither: then it bridges the cell
        ``[lo, hi]`` around ``t*`` (its grid cell, narrowed to the nearest cut
        points on either side) by a straight line. The envelope's slopes are ``-1`` or ``0`` left of ``t*``
        and ``+1`` or ``0`` right of it (``-1, +1`` for ``a, b >= 1/2``, else
        one is ``0``), so the line adds a triangle of area
        ``(t* - lo)(hi - t*)`` times ``1`` (both slopes) or ``1/2`` (one), with
        its centroid at ``(lo + t* + hi) / 3``.

        A set or pair that no lane activates is skipped; an inactive lane adds
        exact zeros, so every lane gets the single world's number bit for bit.
        The result equals the former interval-by-interval sum to rounding (~1e-15).
        """
        ops = self._ops
        i, a0, a1 = _memberships(e, ops)
        j, b0, b1 = _memberships(de, ops)
        cell = 6 * i + j
        w = _strengths(a0, a1, b0, b1, cell, self.lanes, ops)  # min AND, max per consequent
        sets, has_nb, has_pb, pairs = _ALL if self.lanes is not None else _CELL_DOMAINS[cell]
        area, moment = _whole_sets(w, sets, has_nb, has_pb, ops.anywhere)
        for q in pairs:
            area, moment = _pair_terms(w, q, self.subdivisions, ops, area, moment)
        return moment / area



def _whole_sets(w, sets, has_nb: bool, has_pb: bool, anywhere) -> tuple[Any, Any]:
    """The whole clipped sets' area (in units of the spacing S) and moment (in [-10, 10] units
    times that), summed in the order of ``sets``, then NB's and PB's inner halves
    (:meth:`FastFuzzyRule._mamdani`)."""
    area = 0.0
    moment = 0.0
    for k in sets:
        x = w[k]
        if not anywhere(x > 0.0):
            continue
        x = x * (2.0 - x)
        area = area + x
        moment = moment + CENTRES[k] * x
    if has_nb and anywhere(w[0] > 0.0):
        x = w[0]
        a_t = x - 0.5 * x * x
        area = area + a_t
        moment = moment + (CENTRES[0] * a_t + _SPACING * x * (0.5 - x * (0.5 - x / 6.0)))
    if has_pb and anywhere(w[6] > 0.0):
        x = w[6]
        a_t = x - 0.5 * x * x
        area = area + a_t
        moment = moment + (CENTRES[6] * a_t - _SPACING * x * (0.5 - x * (0.5 - x / 6.0)))
    return area, moment


def _pair_terms(w, q: int, n: int, ops, area, moment) -> tuple[Any, Any]:
    """``area`` and ``moment`` with the neighbouring sets ``q`` and ``q + 1``'s terms: less their
    overlap, plus scikit-fuzzy's bridge at the crossing ``t*`` on its grid of ``n`` cells
    (:meth:`FastFuzzyRule._mamdani`); unchanged when no lane activates both."""
    anywhere = ops.anywhere
    select = ops.select
    a = w[q]
    b = w[q + 1]
    active = (a > 0.0) & (b > 0.0)
    if not anywhere(active):
        return area, moment
    both = (a >= 0.5) & (b >= 0.5)
    first = a <= b
    ts = select(both, 0.5, select(first, a, 1.0 - b))
    o = select(active, select(both, 0.25, select(first, a - a * a, b - b * b)), 0.0)
    area = area - o
    moment = moment - _PAIR_MIDS[q] * o
    g = ts * n
    m = ops.floor(g)  # g > 0
    ca = 1.0 - a
    # t* on the grid or a cut point: nothing is bridged (the values are finite: the
    # comparisons' complements are their negations)
    off_cut = (g - m > 1e-9) & (m + 1 - g > 1e-9) & (abs(ts - ca) > 1e-12) & (abs(ts - b) > 1e-12)
    bridged = active & off_cut
    if not anywhere(bridged):
        return area, moment
    lo = m / n
    hi = (m + 1) / n
    lo = select((ca < ts) & (lo < ca), ca, lo)
    hi = select((ca >= ts) & (ca < hi), ca, hi)
    lo = select((b < ts) & (lo < b), b, lo)
    hi = select((b >= ts) & (b < hi), b, hi)
    tri = select(bridged, select(both, 1.0, 0.5) * (ts - lo) * (hi - ts), 0.0)
    area = area + tri
    moment = moment + tri * (CENTRES[q] + _SPACING * (lo + ts + hi) / 3.0)
    return area, moment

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

    For a batch, ``bound`` and the numbers of ``params`` (the output map too) are arrays of one
    value per world, the inference one for all.
    """

    def __init__(self, params: FuzzyParams, bound: float, period_s: float) -> None:
        lanes.check_range("sigma_bound", bound, 0.0)
        check_range("period_s", period_s, 0.0)
        n = lanes.count(bound, params.error_range_n, params.rate_range_n_per_s, params.universe_subdivisions,
                        params.output_map)
        self.lanes = n
        self.params = params
        self.bound = bound if n is not None else float(bound)
        self.period_s = period_s
        self.rule = FastFuzzyRule(params.inference, lanes.spread(params.universe_subdivisions, n))
        self._evaluate = self.rule.evaluate  # bound once: sigma() runs every sample
        self._k_e = UNIVERSE_HALF_WIDTH / params.error_range_n
        self._k_de = UNIVERSE_HALF_WIDTH / params.rate_range_n_per_s
        paper = params.output_map == "paper"
        self._scale = lanes.where(paper, bound / UNIVERSE_HALF_WIDTH, bound / (2.0 * UNIVERSE_HALF_WIDTH))
        self._offset = lanes.where(paper, 0.0, bound / 2.0)
        self.reset()

    def structure(self) -> tuple:
        return (type(self), self.rule.inference)

    def sigma(self, e_f: float) -> float:
        e_prev = self._e_prev
        self._e_prev = e_f
        de_f = 0.0 if e_prev is None else (e_f - e_prev) / self.period_s
        self.sigma_star = s = self._evaluate(self._k_e * e_f, self._k_de * de_f)
        return self._scale * s + self._offset

    def reset(self) -> None:
        self._e_prev: float | None = None
        self.sigma_star = lanes.zeros(self.lanes)
