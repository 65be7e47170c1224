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
    ``(-1)^i binom(alpha, i)``.
    """
    c = np.empty(count)
    c[0] = 1.0
    for i in range(1, count):
        c[i] = c[i - 1] * (1.0 - (alpha + 1.0) / i)
    return c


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
    """``None`` for one world; the number of worlds of a batch made by :meth:`stack`."""

    @classmethod
    def stack(cls, parts: list[FractionalOperator]) -> FractionalOperator:
        """One operator stepping ``len(parts)`` worlds in lockstep, each with its part's
        coefficients (its lanes); the parts must share their structure (memory, order)."""
        raise NotImplementedError(f"{cls.__name__} has no batched form")

    def structure(self) -> tuple:
        """What worlds sharing a batch must have in common (a hashable key)."""
        return (type(self),)


class GrunwaldLetnikov(FractionalOperator):
    """Grunwald-Letnikov derivative, eq. (1)-(2), with a short memory of ``L`` samples.

    ``D^alpha x_k = T^-alpha * sum_{i=0}^{min(k, L)} C_i x_{k-i}``.

    Args:
        alpha: order, ``0 <= alpha <= 2`` (``alpha = 1`` is the first difference,
            ``alpha = 2`` the second difference, ``alpha = 0`` the identity).
        period_s: sample period ``T`` [s].
        memory: ``L``, the number of past samples kept (``L >= 1``); a memory at
            least as long as the run is the full-memory definition.
    """

    def __init__(self, alpha: float, period_s: float, memory: int) -> None:
        check_range("alpha", alpha, 0.0, 2.0, lo_open=False, hi_open=False)
        check_range("period_s", period_s, 0.0)
        check_int("memory", memory, 1)
        self.alpha = float(alpha)
        self.period_s = float(period_s)
        self.memory = memory
        scale = period_s ** (-alpha)
        n = memory + 1
        self._n = n
        self._coef = gl_coefficients(alpha, n) * scale  # (L+1,) weights incl. T^-alpha
        self._coef_past = self._coef[1:].copy()  # (L,)
        self._feed = float(self._coef[0])
        self._buf = np.zeros(2 * n)  # doubled ring buffer: a contiguous window always exists
        self._pos = 0

    @property
    def feedthrough(self) -> float:
        return self._feed

    def structure(self) -> tuple:
        return (type(self), self.memory)

    @classmethod
    def stack(cls, parts: list[GrunwaldLetnikov]) -> GrunwaldLetnikov:
        lanes.same(parts, "memory")
        out = object.__new__(cls)
        out.__dict__.update(parts[0].__dict__)
        out.lanes = len(parts)
        out.alpha = lanes.stack([p.alpha for p in parts])
        out._coef = np.stack([p._coef for p in parts])  # (lanes, L+1)
        out._coef_past = np.ascontiguousarray(out._coef[:, 1:])
        out._feed = lanes.stack([p._feed for p in parts])
        out._buf = np.zeros((out.lanes, 2 * out._n))
        out._pos = 0
        return out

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
        check_range("alpha", alpha, 0.0, 2.0, lo_open=False, hi_open=False)
        check_range("period_s", period_s, 0.0)
        check_int("order", order, 1)
        check_range("w_h", w_h, 0.0, math.pi / period_s)
        check_range("w_b", w_b, 0.0, w_h)
        check_choice("variant", variant, self.VARIANTS)
        self.alpha = float(alpha)
        self.period_s = float(period_s)
        self.order, self.w_b, self.w_h, self.variant = order, float(w_b), float(w_h), variant
        n_int = int(math.floor(alpha))
        nu = alpha - n_int
        self.integer_order = n_int
        self.nu = nu
        # Sections y = b0 x + b1 x_prev - a1 y_prev, as (b0, b1, a1).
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
        self._sections = sections
        self._b0 = [sec[0] for sec in sections]
        self._b1 = [sec[1] for sec in sections]
        self._a1 = [sec[2] for sec in sections]
        self._feed = math.prod(self._b0)
        self._x_prev = [0.0] * len(sections)
        self._y_prev = [0.0] * len(sections)

    @property
    def feedthrough(self) -> float:
        return self._feed

    def frequency_response(self, w_rad_s: np.ndarray) -> np.ndarray:
        """Complex response of the discrete operator at ``z = exp(j w T)``."""
        return _cascade_response(self._sections, np.asarray(w_rad_s, dtype=float), self.period_s)

    def structure(self) -> tuple:
        return (type(self), len(self._b0))

    @classmethod
    def stack(cls, parts: list[Oustaloup]) -> Oustaloup:
        out = object.__new__(cls)
        out.__dict__.update(parts[0].__dict__)
        if len({len(p._b0) for p in parts}) != 1:
            raise ValueError("Oustaloup: worlds with different numbers of sections cannot share a batch")
        out.lanes = len(parts)
        out.alpha = lanes.stack([p.alpha for p in parts])
        out._sections = None  # per lane: frequency_response() is for one world
        out._b0 = [lanes.stack(col) for col in zip(*(p._b0 for p in parts))]
        out._b1 = [lanes.stack(col) for col in zip(*(p._b1 for p in parts))]
        out._a1 = [lanes.stack(col) for col in zip(*(p._a1 for p in parts))]
        out._feed = lanes.stack([p._feed for p in parts])
        out.reset()
        return out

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
