"""An explicit PI force controller as a fuzzy_foaic strategy.

``u_k = k_p c_k + k_i T sum_{j<=k} c_j`` with the force error ``c = f_d - f_e`` [N]
and the offset ``u`` [m] into the surface. On a spring ``f_e = k_e (x_r + u - x_e)``
the integral term removes the steady-state error for any stiffness.
"""

from dataclasses import dataclass

from fuzzy_foaic.control import Validated, param


@dataclass(frozen=True)
class PIParams(Validated):
    kp: float = param(2e-5, unit="m/N", low=0.0, high=1e-2, low_open=False, search=(1e-6, 1e-3, "log"),
                      doc="proportional gain")
    ki: float = param(2e-3, unit="m/(N s)", low=0.0, high=1.0, low_open=False, search=(1e-4, 1e-1, "log"),
                      doc="integral gain")


class PIForceControl:
    name = "pi"
    title = "PI force"
    Params = PIParams

    def __init__(self, period_s: float, kp: float = 2e-5, ki: float = 2e-3) -> None:
        self.period_s, self.kp, self.ki = period_s, kp, ki
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0  # [N s]

    def step(self, f_e: float, f_d: float) -> float:
        c = f_d - f_e
        self.integral += c * self.period_s
        return self.kp * c + self.ki * self.integral

    def signals(self) -> dict[str, float]:
        return {"integral_n_s": self.integral}
