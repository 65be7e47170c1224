"""The wrist force/torque sensor as the controller sees it: a per-sample pipeline.

The plant gives the normal force from the wrist sensor with the tool's weight and
inertia removed (:meth:`fuzzy_foaic.plants.base.Plant.observed_force`); the loop adds
the seeded white noise (drawn where it always was, so the default scenarios keep
their numbers bit for bit). :class:`ForceSensorPipeline` then applies, per control
period ``k`` (``t = k T``), in this order:

1. **bias**: ``+ b0 + b1 t`` (``bias_n`` [N], ``bias_drift_n_per_s`` [N/s]);
2. **quantisation** (the sensor's ADC): ``r round(f / r)``, ``r = resolution_n`` [N];
3. **delay** (transport, fieldbus): the reading of ``delay_samples`` periods ago;
4. **low-pass** (the controller's filter):

   * ``none``;
   * ``first-order``: ``y_k = a x_k + (1 - a) y_{k-1}``, ``a = filter_coefficient``, the
     exponential smoothing of ros2_controllers' admittance controller
     (``ft_sensor.filter_coefficient``, default 0.05 there; control_toolbox's
     ``exponentialSmoothing``); time constant ``tau = -T / ln(1 - a)``;
   * ``butterworth``: ``butterworth_order``, cut-off ``cutoff_hz`` [Hz], designed by
     ``scipy.signal.butter`` (digital, bilinear transform at ``fs = 1/T``);

   both run as one direct-form II transposed IIR filter ``(b, a)``, started in its
   steady state for the first sample (a filter powered before the run);
5. **tare** (``tare = true``): the reading at rest at ``t = 0``, before contact, is
   subtracted from every sample, as users zero a sensor on a real robot. The tare
   value is the noise-free reading at rest (a tare averages many readings, so the
   noise averages out); a bias drift after the tare is not removed.

All stages at their defaults make the pipeline the identity (:attr:`identity`), and
the loop then skips it. Plain float arithmetic: it runs every control period.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

LOWPASS_KINDS = ("none", "first-order", "butterworth")


def first_order_coefficients(alpha: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(b, a)`` of ``y_k = alpha x_k + (1 - alpha) y_{k-1}``: ``b = (alpha,)``, ``a = (1, alpha - 1)``."""
    return (alpha, 0.0), (1.0, alpha - 1.0)


def butterworth_coefficients(
    order: int, cutoff_hz: float, period_s: float
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(b, a)`` of a digital Butterworth low-pass of ``order`` with its -3 dB point at
    ``cutoff_hz`` [Hz], sampled at ``1 / period_s`` (``scipy.signal.butter``)."""
    from scipy.signal import butter

    b, a = butter(order, cutoff_hz, btype="low", fs=1.0 / period_s)
    return tuple(float(x) for x in b), tuple(float(x) for x in a)


class IIRFilter:
    """A linear filter ``a[0] y_k = sum b_i x_{k-i} - sum_{i>=1} a_i y_{k-i}`` in direct form II
    transposed, one sample at a time (the recursion ``scipy.signal.lfilter`` runs on arrays).

    Args:
        b, a: numerator and denominator coefficients (``a[0] != 0``), equal lengths after padding.
    """

    def __init__(self, b: Sequence[float], a: Sequence[float]) -> None:
        n = max(len(b), len(a))
        a0 = float(a[0])
        if a0 == 0.0:
            raise ValueError("a[0] = 0 is not allowed: the filter is not causal")
        self.b = [float(x) / a0 for x in b] + [0.0] * (n - len(b))
        self.a = [float(x) / a0 for x in a] + [0.0] * (n - len(a))
        self.z = [0.0] * (n - 1)

    @property
    def dc_gain(self) -> float:
        """``H(1) = sum b / sum a``."""
        return sum(self.b) / sum(self.a)

    def reset(self, x0: float = 0.0) -> None:
        """State of the filter at rest with a constant input ``x0`` (output ``H(1) x0``)."""
        b, a, n = self.b, self.a, len(self.b)
        y0 = self.dc_gain * x0
        # steady state of z_i = b_{i+1} x - a_{i+1} y + z_{i+1}: summed from the end
        z = [0.0] * (n - 1)
        acc = 0.0
        for i in range(n - 2, -1, -1):
            acc += b[i + 1] * x0 - a[i + 1] * y0
            z[i] = acc
        self.z = z

    def step(self, x: float) -> float:
        """One sample in, one sample out."""
        b, a, z = self.b, self.a, self.z
        y = b[0] * x + (z[0] if z else 0.0)
        last = len(z) - 1
        for i in range(last):
            z[i] = b[i + 1] * x - a[i + 1] * y + z[i + 1]
        if last >= 0:
            z[last] = b[last + 1] * x - a[last + 1] * y
        return y


class ForceSensorPipeline:
    """Bias, quantisation, delay, low-pass and tare of the normal force (module docstring).

    Args:
        params: the scenario's :class:`~fuzzy_foaic.scenario.schema.SensorParams`.
        period_s: the control period ``T`` [s] (the sample time of every stage).
    """

    def __init__(self, params, period_s: float) -> None:
        self.params = params
        self.period_s = period_s
        self.bias_n = float(params.bias_n)
        self.drift_n_per_s = float(params.bias_drift_n_per_s)
        self.resolution_n = float(params.resolution_n)
        self.delay = int(params.delay_samples)
        self.tare = bool(params.tare)
        if params.lowpass == "first-order":
            self.filter: IIRFilter | None = IIRFilter(*first_order_coefficients(params.filter_coefficient))
        elif params.lowpass == "butterworth":
            self.filter = IIRFilter(*butterworth_coefficients(params.butterworth_order, params.cutoff_hz, period_s))
        else:
            self.filter = None
        self.identity = (
            self.bias_n == 0.0
            and self.drift_n_per_s == 0.0
            and self.resolution_n == 0.0
            and self.delay == 0
            and self.filter is None
            and not self.tare
        )
        """Every stage off: the output is the input (the loop then skips the pipeline)."""
        self.offset_n = 0.0
        self._buffer: deque[float] = deque()
        self._started = False

    def quantise(self, f: float) -> float:
        """``r round(f / r)`` [N] (``r = resolution_n``; none when ``r = 0``)."""
        r = self.resolution_n
        return r * round(f / r) if r > 0.0 else f

    def reset(self, rest_force_n: float = 0.0) -> None:
        """Start again; ``rest_force_n`` [N] is the noise-free reading at rest at ``t = 0``
        (what the tare zeroes: the bias plus any force on the tool before contact)."""
        self._buffer = deque(maxlen=self.delay + 1)
        self._started = False
        self.offset_n = self.quantise(rest_force_n + self.bias_n) if self.tare else 0.0

    def process(self, f_n: float, t: float) -> float:
        """The force [N] the controller sees at time ``t`` [s] for the sensor's input ``f_n``
        [N] (the compensated, noisy normal force)."""
        x = f_n + self.bias_n + self.drift_n_per_s * t if (self.bias_n or self.drift_n_per_s) else f_n
        x = self.quantise(x)
        buf = self._buffer
        if not self._started:
            # a sensor and filter powered before the run: the history is the first reading
            buf.extend([x] * (self.delay + 1))
            if self.filter is not None:
                self.filter.reset(x)
            self._started = True
        else:
            buf.append(x)
        x = buf[0]
        if self.filter is not None:
            x = self.filter.step(x)
        return x - self.offset_n if self.tare else x

    @staticmethod
    def first_order_time_constant_s(alpha: float, period_s: float) -> float:
        """``tau = -T / ln(1 - alpha)`` [s] of the exponential smoothing."""
        return -period_s / math.log(1.0 - alpha) if alpha < 1.0 else 0.0
