"""Online fractional-order derivative operators ``D^alpha`` at a fixed sample period.

Two discrete operators share one interface, :class:`FractionalOperator`:

* :class:`GrunwaldLetnikov` -- eq. (1)-(2) of the paper, short-memory principle.
* :class:`Oustaloup` -- Oustaloup's recursive pole/zero approximation [32] of
  ``s^nu`` (``nu`` the fractional part of ``alpha``) over ``[w_b, w_h]``,
  discretised by the bilinear transform, times a backward difference for each
  integer order.

The third "operator" of the paper, the integer-order approximation (IOA, eq. 6),
is not a derivative operator but an admittance form; it lives in
:mod:`fuzzy_foaic.control.admittance`.

Each operator is affine in its newest input: ``y_k = feedthrough * x_k +
free_response()``, where ``free_response`` depends only on past samples. The
admittance laws use this to solve their implicit update for ``x_k`` exactly.
Samples before the first one are zero (lower terminal ``a = 0``).
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod

import numpy as np

from .._check import check_choice, check_int, check_range
from . import lanes

GL_MEMORY_MAX = 100_000
"""Largest Grunwald-Letnikov memory [samples] (a dot product of that length per step, ~0.8 MB)."""
OUSTALOUP_ORDER_MAX = 50
"""Largest Oustaloup order ``N`` (``2N + 1`` first-order sections stepped in Python)."""


def gl_coefficients(alpha: float, count: int) -> np.ndarray:
    """Grunwald-Letnikov weights ``C_0 .. C_{count-1}`` by the recursion of eq. (2).

    ``C_0 = 1``, ``C_i = C_{i-1} (1 - (alpha + 1) / i)``; they equal
    ``(-1)^i binom(alpha, i)``. For lanes of ``alpha``, one row of weights per lane.
    """
    c = np.empty((count, *np.shape(alpha)))
    c[0] = 1.0
    for i in range(1, count):
        c[i] = c[i - 1] * (1.0 - (alpha + 1.0) / i)
    return np.ascontiguousarray(np.moveaxis(c, 0, -1))


class FractionalOperator(ABC):
    """One sample in, one value out: ``y_k ~ D^alpha x(t)`` at ``t = k T``."""

    alpha: float
    period_s: float

    @property
    @abstractmethod
    def feedthrough(self) -> float:
        """Coefficient of the newest sample: ``y_k = feedthrough * x_k + free_response()``."""

    @abstractmethod
    def free_response(self) -> float:
        """Output the operator would give for ``x_k = 0`` (the past samples' part)."""

    @abstractmethod
    def step(self, x: float) -> float:
        """Take sample ``x_k``, return ``y_k`` and advance one period."""

    @abstractmethod
    def reset(self) -> None:
        """Forget the history (all past samples zero)."""

    lanes: int | None = None
    """``None`` for one world; for a batch (its numbers given as arrays), the number of worlds."""

    def structure(self) -> tuple:
        """What worlds sharing a batch must have in common (a hashable key)."""
        return (type(self),)


class GrunwaldLetnikov(FractionalOperator):
    """Grunwald-Letnikov derivative, eq. (1)-(2), with a short memory of ``L`` samples.

    ``D^alpha x_k = T^-alpha * sum_{i=0}^{min(k, L)} C_i x_{k-i}``.

    Args:
        alpha: order, ``0 <= alpha <= 2`` (``alpha = 1`` is the first difference,
            ``alpha = 2`` the second difference, ``alpha = 0`` the identity); or an array of
            one order per world (a batch).
        period_s: sample period ``T`` [s].
        memory: ``L``, the number of past samples kept (``L >= 1``); a memory at
            least as long as the run is the full-memory definition. One for a batch.
    """

    def __init__(self, alpha: float, period_s: float, memory: int) -> None:
        lanes.check_range("alpha", alpha, 0.0, 2.0, lo_open=False, hi_open=False)
        check_range("period_s", period_s, 0.0)
        memory = lanes.one("memory", memory)
        check_int("memory", memory, 1)
        self.lanes = lanes.count(alpha)
        self.alpha = alpha if self.lanes is not None else float(alpha)
        self.period_s = float(period_s)
        self.memory = memory
        scale = lanes.each(_power, period_s, -alpha)  # T^-alpha
        n = memory + 1
        self._n = n
        coef = gl_coefficients(alpha, n) * np.reshape(scale, (*np.shape(scale), 1))
        self._coef = coef  # (L+1,) weights incl. T^-alpha; (lanes, L+1) for a batch
        self._coef_past = self._coef[..., 1:].copy()  # (L,) or (lanes, L), contiguous
        self._feed = float(coef[0]) if self.lanes is None else coef[:, 0].copy()
        self._buf = np.zeros((*coef.shape[:-1], 2 * n))  # doubled ring buffer: a contiguous window always exists
        self._pos = 0

    @property
    def feedthrough(self) -> float:
        return self._feed

    def structure(self) -> tuple:
        return (type(self), self.memory)

    # ``...`` indexes the samples' axis: the last of a 1-D buffer (one world) or of a
    # (lanes, 2 n) one (a batch), whose rows step together
    def free_response(self) -> float:
        p = self._pos
        return lanes.rowdot(self._coef_past, self._buf[..., p + 1 : p + self._n])

    def step(self, x: float) -> float:
        p = self._pos
        buf = self._buf
        buf[..., p] = x
        buf[..., p + self._n] = x
        y = lanes.rowdot(self._coef, buf[..., p : p + self._n])
        self._pos = (p - 1) % self._n
        return y

    def reset(self) -> None:
        self._buf[...] = 0.0
        self._pos = 0


def oustaloup_zpk(nu: float, order: int, w_b: float, w_h: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Oustaloup's continuous approximation of ``s^nu`` on ``[w_b, w_h]`` rad/s.

    ``G(s) = K prod_{k=-N}^{N} (s + w'_k) / (s + w_k)`` with
    ``w'_k = w_b (w_h/w_b)^((k + N + (1 - nu)/2) / (2N + 1))``,
    ``w_k  = w_b (w_h/w_b)^((k + N + (1 + nu)/2) / (2N + 1))``, ``K = w_h^nu``.

    Returns the zeros and poles as positive corner frequencies (the roots are
    ``-w'_k`` and ``-w_k``) and the gain ``K``.
    """
    k = np.arange(-order, order + 1)
    ratio = w_h / w_b
    zeros = w_b * ratio ** ((k + order + 0.5 * (1.0 - nu)) / (2 * order + 1))
    poles = w_b * ratio ** ((k + order + 0.5 * (1.0 + nu)) / (2 * order + 1))
    return zeros, poles, float(w_h**nu)


class Oustaloup(FractionalOperator):
    """Oustaloup recursive approximation of ``D^alpha``, discretised for period ``T``.

    ``alpha = n + nu`` with ``n`` integer and ``0 <= nu < 1``: the fractional
    part ``s^nu`` is Oustaloup's filter (:func:`oustaloup_zpk`); the integer
    part is ``n`` backward differences ``(1 - z^-1) / T`` (stable and causal;
    they add a phase lag of ``w T / 2`` each, about 1 deg at ``w = 10`` rad/s
    for ``T = 4`` ms).

    ``variant = "refined"`` (default) multiplies the classic filter by the
    correction factor of Xue, Zhao and Chen (2006), ``(d s^2 + b w_h s) /
    (d (1 - nu) s^2 + b w_h s + d nu)`` with ``b = 10``, ``d = 9``, which
    removes most of the classic filter's phase sag near the band edges (about
    4 deg one decade inside the band for ``nu = 0.7``, against 0.4 deg); the
    gain is then normalised so that ``|G(j w_c)| = w_c^nu`` at the band centre
    ``w_c = sqrt(w_b w_h)``. ``variant = "classic"`` is Oustaloup's filter with
    ``K = w_h^nu``.

    Every pole/zero pair is a first-order section discretised by the bilinear
    (Tustin) transform, prewarped at the pair's geometric mean; the sections
    are kept as a cascade (well conditioned, unlike one high-degree polynomial).
    ``w_h`` must stay below the Nyquist rate ``pi / T``.

    Args:
        alpha: order, ``0 <= alpha <= 2``.
        period_s: sample period ``T`` [s].
        order: ``N``, giving ``2N + 1`` pole/zero pairs (``N >= 1``).
        w_b, w_h: band edges [rad/s], ``0 < w_b < w_h < pi / T``.
        variant: ``"refined"`` or ``"classic"``.

    ``alpha``, ``w_b`` and ``w_h`` may be arrays of one value per world (a batch); the worlds
    of a batch share ``order``, ``variant`` and the number of sections.
    """

    VARIANTS = ("refined", "classic")

    def __init__(
        self,
        alpha: float,
        period_s: float,
        order: int = 5,
        w_b: float = 0.01,
        w_h: float = 100.0,
        variant: str = "refined",
    ) -> None:
        lanes.check_range("alpha", alpha, 0.0, 2.0, lo_open=False, hi_open=False)
        check_range("period_s", period_s, 0.0)
        order = lanes.one("order", order)
        check_int("order", order, 1)
        lanes.check_range("w_h", w_h, 0.0, math.pi / period_s)
        lanes.check_range("w_b", w_b, 0.0, w_h)
        variant = lanes.one("variant", variant)
        check_choice("variant", variant, self.VARIANTS)
        self.lanes = lanes.count(alpha, w_b, w_h)
        if self.lanes is None:
            alpha, w_b, w_h = float(alpha), float(w_b), float(w_h)
        self.alpha = alpha
        self.period_s = float(period_s)
        self.order, self.w_b, self.w_h, self.variant = order, w_b, w_h, variant
        self.integer_order = lanes.each(math.floor, alpha)
        self.nu = alpha - self.integer_order

        def design(a: float, low: float, high: float) -> tuple[tuple[tuple[float, float, float], ...], float]:
            sections = _oustaloup_sections(a, self.period_s, order, low, high, variant)
            return sections, math.prod(sec[0] for sec in sections)

        # one world's design per lane (pow, tan, sqrt, a complex response: lanes.each)
        self._sections, self._feed = lanes.each(design, alpha, w_b, w_h)
        self._b0 = [sec[0] for sec in self._sections]
        self._b1 = [sec[1] for sec in self._sections]
        self._a1 = [sec[2] for sec in self._sections]
        self.reset()

    @property
    def feedthrough(self) -> float:
        return self._feed

    def frequency_response(self, w_rad_s: np.ndarray) -> np.ndarray:
        """Complex response of the discrete operator at ``z = exp(j w T)`` (for a batch, one row per world)."""
        w = np.asarray(w_rad_s, dtype=float)
        if self.lanes is None:
            return _cascade_response(self._sections, w, self.period_s)
        rows = [[tuple(float(c[i]) for c in sec) for sec in self._sections] for i in range(self.lanes)]
        return np.array([_cascade_response(sections, w, self.period_s) for sections in rows])

    def structure(self) -> tuple:
        return (type(self), len(self._b0))

    def free_response(self) -> float:
        v = 0.0
        for b0, b1, a1, xp, yp in zip(self._b0, self._b1, self._a1, self._x_prev, self._y_prev):
            v = b0 * v + b1 * xp - a1 * yp
        return v

    def step(self, x: float) -> float:
        xp, yp = self._x_prev, self._y_prev
        v = x
        for i, (b0, b1, a1) in enumerate(zip(self._b0, self._b1, self._a1)):
            y = b0 * v + b1 * xp[i] - a1 * yp[i]
            xp[i] = v
            yp[i] = y
            v = y
        return v

    def reset(self) -> None:
        n = len(self._b0)
        self._x_prev = [lanes.zeros(self.lanes) for _ in range(n)]
        self._y_prev = [lanes.zeros(self.lanes) for _ in range(n)]


@functools.lru_cache(maxsize=8192)
def _oustaloup_sections(alpha: float, period_s: float, order: int, w_b: float, w_h: float,
                        variant: str) -> tuple[tuple[float, float, float], ...]:  # fmt: skip
    """One world's cascade: sections ``y = b0 x + b1 x_prev - a1 y_prev`` as ``(b0, b1, a1)``
    (:class:`Oustaloup`). Kept for the process: a batch's lanes reuse the designs their worlds'
    single forms made (about 0.1 ms each)."""
    n_int = int(math.floor(alpha))
    nu = alpha - n_int
    sections: list[tuple[float, float, float]] = []
    if nu > 0.0:
        zeros, poles, gain = oustaloup_zpk(nu, order, w_b, w_h)
        pairs = list(zip(zeros, poles))
        if variant == "refined":
            b, d = 10.0, 9.0
            # d (1-nu) s^2 + b w_h s + d nu = d (1-nu) (s + p1)(s + p2)
            disc = math.sqrt((b * w_h) ** 2 - 4.0 * d * d * nu * (1.0 - nu))
            p1 = (b * w_h - disc) / (2.0 * d * (1.0 - nu))
            p2 = (b * w_h + disc) / (2.0 * d * (1.0 - nu))
            pairs += [(0.0, p1), (b * w_h / d, p2)]
        sections = [_bilinear_first_order(float(wz), float(wp), period_s) for wz, wp in pairs]
        if variant == "refined":
            w_c = math.sqrt(w_b * w_h)
            gain = w_c**nu / float(abs(_cascade_response(sections, np.array([w_c]), period_s)[0]))
        b0, b1, a1 = sections[0]
        sections[0] = (gain * b0, gain * b1, a1)
    inv_t = 1.0 / period_s
    for _ in range(n_int):
        sections.append((inv_t, -inv_t, 0.0))
    if not sections:  # alpha == 0: identity
        sections.append((1.0, 0.0, 0.0))
    return tuple(sections)


def _power(base: float, exponent: float) -> float:
    """``base ** exponent`` (C's ``pow``), one lane at a time (:func:`~fuzzy_foaic.control.lanes.each`)."""
    return base**exponent


def _bilinear_first_order(w_zero: float, w_pole: float, period_s: float) -> tuple[float, float, float]:
    """``(s + w_zero) / (s + w_pole)`` by Tustin, prewarped at ``sqrt(w_zero w_pole)``
    (at ``w_pole`` for a zero at the origin); returns ``(b0, b1, a1)``."""
    w_m = math.sqrt(w_zero * w_pole) if w_zero > 0.0 else w_pole
    c = w_m / math.tan(w_m * period_s / 2.0)
    den = c + w_pole
    return (c + w_zero) / den, (w_zero - c) / den, (w_pole - c) / den


def _cascade_response(sections, w_rad_s: np.ndarray, period_s: float) -> np.ndarray:
    z_inv = np.exp(-1j * w_rad_s * period_s)
    h = np.ones_like(z_inv)
    for b0, b1, a1 in sections:
        h = h * (b0 + b1 * z_inv) / (1.0 + a1 * z_inv)
    return h
