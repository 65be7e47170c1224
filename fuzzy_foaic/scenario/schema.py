"""Scenarios: TOML files in ``scenarios/``, validated on load into frozen dataclasses.

A scenario file has the tables ``[scenario]`` (name, description, seed,
optional ``extends``), ``[timing]``, ``[surface]``, ``[force]``, ``[plant]``,
``[sensor]``, ``[path]`` (arms) and ``[strategy.impedance]``, ``[strategy.fractional]``,
``[strategy.adaptive]``, ``[strategy.fuzzy]``, ``[strategy.pre_pid]``, plus an
optional ``[sweep]``. ``extends = "other.toml"`` (relative to the file) starts
from that scenario and overrides only the keys given. Every error is one
:class:`ScenarioError` line naming the key and what is allowed.

Every size and time is bounded (the constants below :class:`ScenarioError`: file
size, ``extends`` depth, nesting, string and array lengths, the physics step, the
physics steps and control periods of a run), and so is the desired force
(below ``plant.force_limit_n``). ``scenario.name`` names files, so it is a plain
file name (no separator, no ``..``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._check import check_choice, check_int, check_range
from ..control.fuzzy import FuzzyParams
from ..control.registry import GROUP_NAMES, resolve
from ..control.strategies import (
    AdaptiveParams,
    FractionalParams,
    ImpedanceParams,
    PIDParams,
    StrategyConfig,
)


class ScenarioError(ValueError):
    """A malformed or inconsistent scenario: one line naming the key and the allowed values.

    The message is kept to one line of at most :data:`MESSAGE_MAX` characters
    (line breaks escaped, an over-long message cut), whatever the input echoed in it.
    """

    def __init__(self, message: object = "") -> None:
        text = str(message).replace("\r", "\\r").replace("\n", "\\n")
        if len(text) > MESSAGE_MAX:
            text = text[: MESSAGE_MAX - 5] + " ..."
        super().__init__(text)


# --------------------------------------------------------------------------- bounds
# Every size and time a scenario can ask for is bounded, so that one run stays under
# about a minute and 2 GB on a 2-core machine (an arm runs about 20x faster than real
# time at T = 4 ms, a physics step costs about 5 us). Outside a bound: a ScenarioError.

MESSAGE_MAX = 500
"""Longest error message [characters]."""
FILE_SIZE_MAX = 1_000_000
"""Largest scenario file [bytes]."""
EXTENDS_DEPTH_MAX = 16
"""Longest ``extends`` chain (files above the one loaded)."""
NESTING_MAX = 8
"""Deepest nesting of tables and arrays in a scenario (``strategy.fractional.alpha`` is 3)."""
KEY_MAX = 64
"""Longest key [characters]."""
NAME_MAX = 64
"""Longest ``scenario.name`` [characters]; it becomes a file name (recordings, ``run``'s folder)."""
DESCRIPTION_MAX = 500
"""Longest ``scenario.description`` [characters], one line."""
STRING_MAX = 1000
"""Longest other string value [characters]."""
ARRAY_MAX = 10_000
"""Most items of an array (and of ``sweep.values``)."""
SWEEP_VALUES_MAX = ARRAY_MAX
"""Most values of a sweep."""
INTEGER_MAX = 2**63 - 1
"""Integers are 64-bit (TOML's own bound)."""
PHYSICS_DT_MIN_S = 1e-5
"""Smallest ``timing.physics_dt_s`` [s]."""
PHYSICS_STEPS_MAX = 5_000_000
"""Most physics steps in a run (``duration_s / physics_dt_s``): about 25 s of MuJoCo on an arm."""
CONTROL_PERIODS_MAX = 150_000
"""Most control periods in a run (``duration_s / period_s``): about 30 s on an arm, 600 s simulated at 4 ms."""


# --------------------------------------------------------------------------- tables


@dataclass(frozen=True)
class TimingParams:
    """Loop timing. The outer (strategy) and inner (computed torque) loops run at ``period_s``."""

    period_s: float = 0.004
    """Control period ``T`` [s] (the paper: 4 ms)."""
    physics_dt_s: float = 0.001
    """MuJoCo time step [s]; must divide ``period_s`` exactly."""
    duration_s: float = 5.0
    """Length of the run [s]."""
    contact_stage_s: float = 1.0
    """End of the contact stage [s]; the tracking stage runs from here to the end (the paper: 0-1 s / 1-5 s)."""

    def __post_init__(self) -> None:
        check_range("period_s", self.period_s, PHYSICS_DT_MIN_S, 1.0, lo_open=False)
        check_range("physics_dt_s", self.physics_dt_s, PHYSICS_DT_MIN_S, self.period_s, lo_open=False, hi_open=False)
        check_range("duration_s", self.duration_s, 0.0, 3600.0, hi_open=False)
        check_range("contact_stage_s", self.contact_stage_s, 0.0, self.duration_s)
        periods = self.duration_s / self.period_s
        if periods > CONTROL_PERIODS_MAX * (1 + 1e-9):
            raise ValueError(
                f"duration_s = {self.duration_s!r} is out of range: allowed (0, {CONTROL_PERIODS_MAX * self.period_s:g}] "
                f"s at period_s = {self.period_s:g} (at most {CONTROL_PERIODS_MAX} control periods a run)"
            )
        steps = self.duration_s / self.physics_dt_s
        if steps > PHYSICS_STEPS_MAX * (1 + 1e-9):
            raise ValueError(
                f"duration_s = {self.duration_s!r} is out of range: allowed (0, {PHYSICS_STEPS_MAX * self.physics_dt_s:g}] "
                f"s at physics_dt_s = {self.physics_dt_s:g} (at most {PHYSICS_STEPS_MAX} physics steps a run)"
            )
        ratio = self.period_s / self.physics_dt_s
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(
                f"physics_dt_s = {self.physics_dt_s!r} does not divide period_s = {self.period_s!r}: "
                "allowed values are period_s / n for a whole n"
            )

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return int(round(self.period_s / self.physics_dt_s))

    @property
    def steps(self) -> int:
        """Control periods in the run."""
        return int(math.floor(self.duration_s / self.period_s + 1e-9))


@dataclass(frozen=True)
class SurfaceParams:
    """The compliant surface, eq. (42): ``k_e(t) = k0 + amplitude sin(frequency t)``."""

    stiffness_n_per_m: float = 4000.0
    """``k0`` [N/m]."""
    stiffness_amplitude_n_per_m: float = 800.0
    """Amplitude of the stiffness variation [N/m], below ``k0``."""
    stiffness_frequency_rad_s: float = math.pi / 2.0
    """Angular frequency of the variation [rad/s] (the paper: pi/2)."""
    damping_n_s_per_m: float = 0.0
    """Surface damping [N s/m]."""
    location_error_m: float = -0.002
    """``delta_p_e`` [m]: estimated minus true surface location along the normal; ``<= 0``
    (the robot starts at rest at the estimated surface, which must not be inside the real one)."""
    friction: float = 0.0
    """Tangential (Coulomb) friction coefficient of the tool-surface contact (the arms' polishing)."""
    # The workpiece's shape (the arms; fuzzy_foaic.plants.shapes, docs/polishing.md). Local frame:
    # origin at the stroke start on the surface, x into it, y along the strokes, z across.
    shape: str = "plane"
    """``plane`` (the wall), ``cylinder`` (axis vertical, convex towards the tool), ``sphere``, ``freeform``."""
    radius_m: float = 0.2
    """Radius of the ``cylinder`` or ``sphere`` [m]."""
    cylinder_length_m: float = 0.5
    """Length of the ``cylinder`` along its axis [m], centred on the strokes."""
    tilt_error_deg: float = 0.0
    """Pose error unknown to the controller: the true workpiece is turned by this [deg] about the
    vertical through the stroke start (with ``location_error_m``, the offset along the normal)."""
    normal_estimate: str = "nominal"
    """The normal the controller uses: ``nominal`` (its geometric model, pose error included),
    ``force`` (the direction of the measured contact force, smoothed with ``normal_filter_coefficient``;
    the sliding friction tilts it by up to ``atan(friction)``) or ``force_compensated`` (the same with
    the force's component along the tip's sliding velocity removed first: the sliding friction)."""
    normal_filter_coefficient: float = 0.05
    """``a`` of the normal estimate's smoothing ``n_k = |(1 - a) n_(k-1) + a n_meas|`` (``force``)."""
    freeform_heights_m: tuple = ()
    """``freeform``: a grid of depths [m] (rows along the strokes, columns across; 4 to 40 each),
    interpolated by a bicubic spline; the patch must be convex (bulge towards the tool)."""
    freeform_y_range_m: tuple = (-0.1, 0.2)
    """``freeform``: the grid's extent along the strokes [m] (local y; 0 is the stroke start)."""
    freeform_z_range_m: tuple = (-0.15, 0.15)
    """``freeform``: the grid's extent across the strokes [m] (local z)."""

    def __post_init__(self) -> None:
        check_choice("shape", self.shape, ("plane", "cylinder", "sphere", "freeform"))
        check_range("radius_m", self.radius_m, 0.05, 10.0, lo_open=False, hi_open=False)
        check_range("cylinder_length_m", self.cylinder_length_m, 0.05, 5.0, lo_open=False, hi_open=False)
        check_range("tilt_error_deg", self.tilt_error_deg, -30.0, 30.0, lo_open=False, hi_open=False)
        check_choice("normal_estimate", self.normal_estimate, ("nominal", "force", "force_compensated"))
        check_range("normal_filter_coefficient", self.normal_filter_coefficient, 0.0, 1.0, hi_open=False)
        for key in ("freeform_y_range_m", "freeform_z_range_m"):
            value = getattr(self, key)
            ok = isinstance(value, (list, tuple)) and len(value) == 2
            ok = ok and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in value)
            if not ok or not -1.0 <= value[0] < 0.0 < value[1] <= 1.0:
                raise ValueError(f"{key} = {value!r}: expected [lo, hi] [m] with -1 <= lo < 0 < hi <= 1")
            object.__setattr__(self, key, (float(value[0]), float(value[1])))
        object.__setattr__(self, "freeform_heights_m", _height_grid(self.freeform_heights_m, self.shape == "freeform"))
        check_range("stiffness_n_per_m", self.stiffness_n_per_m, 0.0, 1e7)
        check_range(
            "stiffness_amplitude_n_per_m", self.stiffness_amplitude_n_per_m, 0.0, self.stiffness_n_per_m, lo_open=False
        )
        check_range("stiffness_frequency_rad_s", self.stiffness_frequency_rad_s, 0.0, 1e4, lo_open=False)
        check_range("damping_n_s_per_m", self.damping_n_s_per_m, 0.0, 1e6, lo_open=False)
        check_range("location_error_m", self.location_error_m, -0.1, 0.0, lo_open=False, hi_open=False)
        check_range("friction", self.friction, 0.0, 2.0, lo_open=False, hi_open=False)

    def stiffness(self, t: float) -> float:
        """``k_e(t)`` [N/m]."""
        return self.stiffness_n_per_m + self.stiffness_amplitude_n_per_m * math.sin(self.stiffness_frequency_rad_s * t)


def _height_grid(value, required: bool) -> tuple:
    """``surface.freeform_heights_m`` as a tuple of rows; a rectangular grid of 4 to 40 x 4 to 40
    finite depths within +-0.2 m whose second differences along each axis are >= 0 (convex)."""
    if not value and not required:
        return ()
    rows = value if isinstance(value, (list, tuple)) else None
    ok = rows is not None and 4 <= len(rows) <= 40 and all(isinstance(r, (list, tuple)) for r in rows)
    ok = ok and len({len(r) for r in rows}) == 1 and 4 <= len(rows[0]) <= 40
    ok = ok and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for r in rows for x in r
    )
    if not ok:
        raise ValueError("freeform_heights_m: expected a grid (list of equal rows) of 4 to 40 x 4 to 40 numbers [m]")
    grid = tuple(tuple(float(x) for x in r) for r in rows)
    if max(abs(x) for r in grid for x in r) > 0.2:
        raise ValueError("freeform_heights_m: a height is out of range: allowed [-0.2, 0.2] m")
    for name, lines in (("rows", [list(c) for c in zip(*grid)]), ("columns", [list(r) for r in grid])):
        for line in lines:
            if min(line[i - 1] - 2 * line[i] + line[i + 1] for i in range(1, len(line) - 1)) < -1e-9:
                raise ValueError(
                    f"freeform_heights_m: not convex along the {name} (a negative second difference); allowed: "
                    "a patch bulging towards the tool (MuJoCo collides a mesh by its convex hull)"
                )
    return grid


FORCE_PROFILES = ("constant", "slope", "sine")


@dataclass(frozen=True)
class ForceParams:
    """Desired normal force ``f_d(t)``: ``magnitude_n`` during the contact stage, then the profile."""

    profile: str = "constant"
    """``constant``; ``slope``: ``+ slope_n_per_s (t - t_c)``; ``sine``: ``+ sine_amplitude_n sin(2 pi f (t - t_c))``."""
    magnitude_n: float = 10.0
    """Force of the contact stage and base of the tracking profile [N]."""
    slope_n_per_s: float = 2.0
    """Ramp rate of the ``slope`` profile [N/s]."""
    sine_amplitude_n: float = 3.0
    """Amplitude of the ``sine`` profile [N], below ``magnitude_n``."""
    sine_frequency_hz: float = 0.5
    """Frequency of the ``sine`` profile [Hz]."""

    def __post_init__(self) -> None:
        check_choice("profile", self.profile, FORCE_PROFILES)
        check_range("magnitude_n", self.magnitude_n, 0.0, 1e4)
        check_range("slope_n_per_s", self.slope_n_per_s, -1e3, 1e3, lo_open=False, hi_open=False)
        check_range("sine_amplitude_n", self.sine_amplitude_n, 0.0, self.magnitude_n, lo_open=False)
        check_range("sine_frequency_hz", self.sine_frequency_hz, 0.0, 100.0)

    def desired(self, t: float, contact_stage_s: float) -> float:
        """``f_d(t)`` [N]."""
        if t < contact_stage_s or self.profile == "constant":
            return self.magnitude_n
        tau = t - contact_stage_s
        if self.profile == "slope":
            return self.magnitude_n + self.slope_n_per_s * tau
        return self.magnitude_n + self.sine_amplitude_n * math.sin(2.0 * math.pi * self.sine_frequency_hz * tau)


PLANTS = ("onedof", "puma560", "ur5", "panda")


@dataclass(frozen=True)
class PlantParams:
    """The robot and its inner loop (computed torque + PD, Pinocchio on the same MJCF)."""

    model: str = "onedof"
    """Plant: ``onedof`` (section 4.2), or the polishing arm: ``puma560`` (section 4.3), ``ur5``, ``panda``."""
    model_mass_scale: float = 0.8
    """Mass and inertia of Pinocchio's model relative to the true one (the paper: 0.8 kg for 1 kg)."""
    kp: float = 1e4
    """Joint PD stiffness gain [1/s^2] (acts on the model's mass matrix)."""
    kd: float = 200.0
    """Joint PD damping gain [1/s]."""
    compensate_joint_damping: bool = False
    """Add the MJCF joints' viscous damping to the computed torque (the 1-DOF friction is unmodelled in the paper)."""
    coulomb_friction_scale: float = 1.0
    """Multiplies the MJCF joints' Coulomb friction (``frictionloss``; the 1-DOF's 4 N of eq. 43): 0 removes it."""
    force_limit_n: float = 1000.0
    """A contact force beyond this [N] counts as divergence: the run stops and is reported unstable.
    The desired force must stay below it over the whole run (checked on load)."""
    max_excursion_m: float = 0.2
    """Workspace bound [m]: a tip farther than this from the true surface along the normal (either
    side, ``|x|``) is a runaway: the run stops, ``stable = false``, ``stop_reason = "runaway: ..."``.
    Must exceed ``|surface.location_error_m|`` and the penetration the desired force needs."""
    contact_lost_tolerance_s: float = 0.25
    """Longest contact loss [s] tolerated in the tracking stage: a true contact force ``<= 0`` for
    longer than this, without a break, stops the run (``stable = false``, ``stop_reason =
    "contact_lost: ..."``). The metric ``contact_lost_s`` sums every loss of that stage."""
    force_feedforward: bool = False
    """Add ``J(q)^T n f_s`` to the computed torque: the wrist sensor's normal force ``f_s`` [N]
    (noise-free) fed forward through the tip Jacobian, so the position loop holds its reference
    in contact (the paper: the position "equal to that commanded, with no tracking delay and error")."""
    force_guard_n: float = 0.0
    """Force guard ``F_g`` [N] (0: off): above it (the force the controller sees) the commanded tip
    retracts along the normal until the force is below ``force_guard_release_fraction F_g``
    (fuzzy_foaic.plants.guard); metrics ``guard_trips``, ``guarded_s``. Below ``force_limit_n``."""
    force_guard_release_fraction: float = 0.8
    """The guard releases below this fraction of ``force_guard_n``."""
    force_guard_retract_m_s: float = 0.02
    """Speed [m/s] at which the guarded command retracts (and later returns to the strategy's)."""

    def __post_init__(self) -> None:
        if not isinstance(self.force_feedforward, bool):
            raise ValueError(f"force_feedforward = {self.force_feedforward!r} is not allowed: choose true or false")
        check_choice("model", self.model, PLANTS)
        check_range("model_mass_scale", self.model_mass_scale, 0.0, 10.0)
        check_range("kp", self.kp, 0.0, 1e8)
        check_range("kd", self.kd, 0.0, 1e5, lo_open=False)
        check_range("coulomb_friction_scale", self.coulomb_friction_scale, 0.0, 100.0, lo_open=False, hi_open=False)
        check_range("force_limit_n", self.force_limit_n, 0.0, 1e7)
        check_range("max_excursion_m", self.max_excursion_m, 0.0, 10.0, hi_open=False)
        check_range("contact_lost_tolerance_s", self.contact_lost_tolerance_s, 0.0, 3600.0, lo_open=False, hi_open=False)
        check_range("force_guard_n", self.force_guard_n, 0.0, self.force_limit_n, lo_open=False)
        check_range("force_guard_release_fraction", self.force_guard_release_fraction, 0.0, 1.0)
        check_range("force_guard_retract_m_s", self.force_guard_retract_m_s, 0.0, 10.0)


@dataclass(frozen=True)
class PathParams:
    """The polishing path of the arm plants (ignored by ``onedof``): strokes along the surface's y.

    The tip holds the stroke start during the contact stage, then moves at
    ``stroke_speed_m_s`` along world y, back and forth over ``stroke_length_m``.
    """

    start_y_m: float = -0.25
    """World y of the stroke start [m]."""
    height_z_m: float = 0.6
    """World z of the strokes [m]."""
    stroke_length_m: float = 0.2
    """Length of one stroke [m]."""
    stroke_speed_m_s: float = 0.05
    """Tangential speed [m/s]."""

    def __post_init__(self) -> None:
        check_range("start_y_m", self.start_y_m, -1.0, 1.0, lo_open=False, hi_open=False)
        check_range("height_z_m", self.height_z_m, 0.0, 1.5)
        check_range("stroke_length_m", self.stroke_length_m, 0.0, 1.0, lo_open=False, hi_open=False)
        check_range("stroke_speed_m_s", self.stroke_speed_m_s, 0.0, 1.0, lo_open=False, hi_open=False)

    def y(self, t: float, contact_stage_s: float) -> float:
        """World y of the tip reference at ``t`` [s]: a triangle wave after the contact stage."""
        travel = max(0.0, t - contact_stage_s) * self.stroke_speed_m_s
        if self.stroke_length_m == 0.0:
            return self.start_y_m
        phase = travel % (2.0 * self.stroke_length_m)
        return self.start_y_m + (phase if phase <= self.stroke_length_m else 2.0 * self.stroke_length_m - phase)


@dataclass(frozen=True)
class SensorParams:
    """The wrist force sensor as the strategy sees it."""

    noise_std_n: float = 0.0
    """Standard deviation of white Gaussian noise on the normal force [N] (drawn from the scenario seed)."""
    # The stages below run in this order (fuzzy_foaic.plants.sensor, docs/polishing.md); their
    # defaults leave the signal as it is.
    bias_n: float = 0.0
    """Constant bias added to the reading [N]."""
    bias_drift_n_per_s: float = 0.0
    """Bias drift [N/s]: the bias grows by this each second (a tare does not remove it)."""
    resolution_n: float = 0.0
    """Quantisation step of the reading [N] (0: none)."""
    delay_samples: int = 0
    """Transport delay [control periods]: the controller sees the reading of that many periods ago."""
    lowpass: str = "none"
    """Low-pass filter on the reading: ``none``, ``first-order`` (exponential smoothing with
    ``filter_coefficient``, as ros2_controllers' admittance controller), ``butterworth``."""
    filter_coefficient: float = 0.05
    """``a`` of ``y_k = a x_k + (1 - a) y_(k-1)`` (``first-order``; ros2_controllers' default 0.05)."""
    butterworth_order: int = 2
    """Order of the ``butterworth`` filter."""
    cutoff_hz: float = 20.0
    """-3 dB frequency of the ``butterworth`` filter [Hz], below the Nyquist frequency ``1 / (2 T)``."""
    tare: bool = False
    """Zero the sensor at ``t = 0``, at rest before contact (its reading then, bias included, is subtracted)."""

    def __post_init__(self) -> None:
        check_range("noise_std_n", self.noise_std_n, 0.0, 1e3, lo_open=False)
        check_range("bias_n", self.bias_n, -1e4, 1e4, lo_open=False, hi_open=False)
        check_range("bias_drift_n_per_s", self.bias_drift_n_per_s, -1e3, 1e3, lo_open=False, hi_open=False)
        check_range("resolution_n", self.resolution_n, 0.0, 1e3, lo_open=False, hi_open=False)
        check_int("delay_samples", self.delay_samples, 0, 1000)
        check_choice("lowpass", self.lowpass, ("none", "first-order", "butterworth"))
        check_range("filter_coefficient", self.filter_coefficient, 0.0, 1.0, hi_open=False)
        check_int("butterworth_order", self.butterworth_order, 1, 8)
        check_range("cutoff_hz", self.cutoff_hz, 0.0, 1e6)
        if not isinstance(self.tare, bool):
            raise ValueError(f"tare = {self.tare!r} is not allowed: choose true or false")


@dataclass(frozen=True)
class SweepParams:
    """Optional: run one strategy over several values of one scenario key."""

    strategy: str
    """The strategy swept (e.g. ``fo-aic``)."""
    parameter: str
    """Dotted scenario key, e.g. ``strategy.fractional.alpha``."""
    values: tuple[float, ...]
    """The values, in order."""
    include: tuple[str, ...] = ()
    """Strategies also run once, unswept, for reference (e.g. ``io-aic``)."""


@dataclass(frozen=True)
class Scenario:
    """A whole validated scenario."""

    name: str
    description: str = ""
    seed: int = 0
    timing: TimingParams = field(default_factory=TimingParams)
    surface: SurfaceParams = field(default_factory=SurfaceParams)
    force: ForceParams = field(default_factory=ForceParams)
    plant: PlantParams = field(default_factory=PlantParams)
    sensor: SensorParams = field(default_factory=SensorParams)
    path: PathParams = field(default_factory=PathParams)
    strategy: StrategyConfig = field(default_factory=StrategyConfig)
    """The built-ins' shared parameter groups (``[strategy.impedance]``, ...)."""
    strategy_tables: dict = field(default_factory=dict, compare=False)
    """``[strategy.<name>]`` tables, by strategy name: validated against that strategy's
    ``Params`` when a run of it is planned (:func:`fuzzy_foaic.bench.loop.build_strategy`)."""
    sweep: SweepParams | None = None
    source: str = ""
    """The file it was loaded from."""
    overrides: dict = field(default_factory=dict, compare=False)
    """The ``--set`` overrides applied on load (dotted key -> value)."""
    raw: dict = field(default_factory=dict, compare=False, repr=False)
    """The merged TOML tables (for re-applying overrides and for the results' metadata)."""

    def desired_force(self, t: float) -> float:
        return self.force.desired(t, self.timing.contact_stage_s)


# --------------------------------------------------------------------------- loading

_TABLES: dict[str, type] = {
    "timing": TimingParams,
    "surface": SurfaceParams,
    "force": ForceParams,
    "plant": PlantParams,
    "sensor": SensorParams,
    "path": PathParams,
}
_STRATEGY_TABLES: dict[str, type] = {
    "impedance": ImpedanceParams,
    "fractional": FractionalParams,
    "adaptive": AdaptiveParams,
    "fuzzy": FuzzyParams,
    "pre_pid": PIDParams,
}
_SCENARIO_KEYS = ("name", "description", "seed", "extends")
_NAME_CHARS = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Load and validate a scenario file; ``overrides`` maps dotted keys to values (``--set``)."""
    path = Path(path)
    raw = _read_merged(path, seen=())
    for key, value in (overrides or {}).items():
        if key == "scenario.extends":
            raise ScenarioError("--set scenario.extends: not allowed (extends is read from the file)")
        _check_document(value, key, depth=len(key.split(".")))
        _set_dotted(raw, key, value)
    scenario = scenario_from_dict(raw, source=str(path))
    return dataclasses.replace(scenario, overrides=dict(overrides or {}))


def scenario_from_dict(raw: dict, source: str = "") -> Scenario:
    """Validate merged TOML tables into a :class:`Scenario`.

    A ``[sweep]`` is checked value by value, rebuilding only the table the swept key is in
    (the time is linear in the number of values)."""
    if not isinstance(raw, dict):
        raise ScenarioError("scenario: expected a table")
    _check_document(raw, "", 0)
    scenario = _scenario_core({k: v for k, v in raw.items() if k != "sweep"}, source)
    if "sweep" not in raw:
        return dataclasses.replace(scenario, raw=raw)
    sweep = _build_sweep(raw["sweep"])
    for i, value in enumerate(sweep.values):  # every swept value must give a valid scenario
        try:
            _replace_key(scenario, sweep.parameter, value)
        except ScenarioError as exc:
            raise ScenarioError(f"sweep.values[{i}] = {value!r}: {exc}") from None
    return dataclasses.replace(scenario, sweep=sweep, raw=raw)


def _scenario_core(raw: dict, source: str) -> Scenario:
    """The scenario of ``raw`` without its sweep (``raw`` holds none)."""
    allowed_top = ("scenario", *(_TABLES), "strategy", "sweep")
    _reject_unknown("", raw, allowed_top)
    head = raw.get("scenario", {})
    _require_table("scenario", head)
    _reject_unknown("scenario", head, _SCENARIO_KEYS)
    name = head.get("name", Path(source).stem if source else "")
    _expect_type("scenario.name", name, str)
    _check_name(name, "name" not in head)
    description = head.get("description", "")
    _expect_type("scenario.description", description, str)
    if len(description) > DESCRIPTION_MAX or not description.isprintable():
        raise ScenarioError(
            f"scenario.description: expected one line of at most {DESCRIPTION_MAX} printable characters "
            f"(got {len(description)} characters)"
        )
    seed = head.get("seed", 0)
    _expect_type("scenario.seed", seed, int)
    _wrap("scenario.", lambda: check_int("seed", seed, 0, 2**32 - 1))

    tables = {key: _build(cls, raw.get(key, {}), key) for key, cls in _TABLES.items()}

    strat_raw = raw.get("strategy", {})
    _require_table("strategy", strat_raw)
    for key, value in strat_raw.items():
        _require_table(f"strategy.{key}", value)
    imp_raw = strat_raw.get("impedance", {})
    if "period_s" in imp_raw:
        raise ScenarioError("strategy.impedance.period_s: not allowed here; set the control period in [timing] period_s")
    parts = {key: _build(cls, strat_raw.get(key, {}), f"strategy.{key}") for key, cls in _STRATEGY_TABLES.items()}
    strategy = _wrap("strategy.", lambda: StrategyConfig(**parts))
    strategy_tables = {k: v for k, v in strat_raw.items() if k not in GROUP_NAMES}
    for key in strategy_tables:
        if not all(c.isalnum() or c in "-_:." for c in key):
            raise ScenarioError(f"strategy.{_show_key(key)}: not a strategy name (letters, digits, '-', '_')")
    scenario = Scenario(
        name=name,
        description=description,
        seed=seed,
        timing=tables["timing"],
        surface=tables["surface"],
        force=tables["force"],
        plant=tables["plant"],
        sensor=tables["sensor"],
        path=tables["path"],
        strategy=strategy,
        strategy_tables=strategy_tables,
        source=source,
        raw=raw,
    )
    _check_consistency(scenario)
    return scenario


def _check_name(name: str, from_file: bool) -> None:
    """``scenario.name`` becomes a file name: letters, digits, ``_ . + -``, no separator, no ``..``."""
    if not name:
        raise ScenarioError("scenario.name: must be a non-empty string")
    if len(name) > NAME_MAX or not _NAME_CHARS.fullmatch(name) or ".." in name:
        where = " (taken from the file name)" if from_file else ""
        raise ScenarioError(
            f"scenario.name = {_show(name)}{where}: expected at most {NAME_MAX} letters, digits, '_', '.', '+' "
            "or '-', starting with a letter or digit, without '..' (it names files)"
        )


def desired_force_range(force: ForceParams, timing: TimingParams) -> tuple[float, float]:
    """Lowest and highest ``f_d(t)`` [N] over the run (the profile's extremes, t in [0, duration_s])."""
    lo = hi = force.magnitude_n
    tracking = max(0.0, timing.duration_s - timing.contact_stage_s)
    if force.profile == "sine" and tracking > 0.0:
        lo, hi = lo - force.sine_amplitude_n, hi + force.sine_amplitude_n
    elif force.profile == "slope":
        end = force.magnitude_n + force.slope_n_per_s * tracking
        lo, hi = min(lo, end), max(hi, end)
    return lo, hi


def _check_consistency(sc: Scenario) -> None:
    """Checks across tables (each table is valid on its own)."""
    timing, force, plant, surface = sc.timing, sc.force, sc.plant, sc.surface
    frac = sc.strategy.fractional
    if frac.operator == "oustaloup" and frac.oustaloup_w_h >= math.pi / timing.period_s:
        raise ScenarioError(
            f"strategy.fractional.oustaloup_w_h = {frac.oustaloup_w_h!r} is out of range: "
            f"allowed (0, {math.pi / timing.period_s:g}) rad/s (below the Nyquist rate pi / T)"
        )
    if surface.shape != "plane" and plant.model == "onedof":
        raise ScenarioError(f"surface.shape = {surface.shape!r}: the 1-DOF plant has a plane only; allowed: 'plane'")
    flat = surface.shape == "plane" and surface.tilt_error_deg == 0.0
    if surface.normal_estimate != "nominal" and (flat or plant.model == "onedof"):
        raise ScenarioError(
            f"surface.normal_estimate = {surface.normal_estimate!r}: the flat, untilted wall's normal is known; "
            "an estimate needs a workpiece on an arm (surface.shape other than 'plane', or surface.tilt_error_deg); "
            "allowed here: 'nominal'"
        )
    if surface.friction != 0.0 and plant.model == "onedof":
        raise ScenarioError(
            f"surface.friction = {surface.friction!r}: the 1-DOF slider has no tangential motion, so no surface "
            "friction (its friction is the joint's, plant.coulomb_friction_scale); allowed: 0"
        )
    if surface.shape == "freeform":
        y_lo, y_hi = surface.freeform_y_range_m
        if sc.path.stroke_length_m >= y_hi:
            raise ScenarioError(
                f"path.stroke_length_m = {sc.path.stroke_length_m:g}: the strokes leave the freeform patch; "
                f"allowed: below surface.freeform_y_range_m[1] = {y_hi:g} m"
            )
    nyquist_hz = 0.5 / timing.period_s
    if sc.sensor.lowpass == "butterworth" and sc.sensor.cutoff_hz >= nyquist_hz:
        raise ScenarioError(
            f"sensor.cutoff_hz = {sc.sensor.cutoff_hz!r} is out of range: allowed (0, {nyquist_hz:g}) Hz "
            "(below the Nyquist frequency 1 / (2 timing.period_s))"
        )
    lo, hi = desired_force_range(force, timing)
    keys = {
        "constant": "force.magnitude_n",
        "sine": "force.magnitude_n + force.sine_amplitude_n",
        "slope": "force.magnitude_n + force.slope_n_per_s (duration_s - contact_stage_s)",
    }
    if hi >= plant.force_limit_n:
        raise ScenarioError(
            f"{keys[force.profile]}: the desired force reaches {hi:g} N, beyond plant.force_limit_n = "
            f"{plant.force_limit_n:g} N; allowed: below it"
        )
    if lo <= 0.0:
        raise ScenarioError(
            f"force.slope_n_per_s = {force.slope_n_per_s:g}: the desired force falls to {lo:g} N by the end of the run; "
            "allowed: staying above 0 N (a contact pushes)"
        )
    start = -surface.location_error_m
    if start >= plant.max_excursion_m:
        raise ScenarioError(
            f"plant.max_excursion_m = {plant.max_excursion_m:g}: the tip starts {start:g} m from the surface "
            "(surface.location_error_m); allowed: beyond that"
        )
    depth = hi / (surface.stiffness_n_per_m - surface.stiffness_amplitude_n_per_m)
    if depth >= plant.max_excursion_m:
        raise ScenarioError(
            f"plant.max_excursion_m = {plant.max_excursion_m:g}: the desired force {hi:g} N needs a penetration of "
            f"{depth:.4g} m on the softest surface (stiffness_n_per_m - stiffness_amplitude_n_per_m); allowed: beyond that"
        )


def with_override(scenario: Scenario, key: str, value: Any) -> Scenario:
    """The same scenario with one dotted key changed (validated again), without its sweep.

    Only the table holding ``key`` is rebuilt; the rest is shared with ``scenario``."""
    return dataclasses.replace(_replace_key(scenario, key, value), overrides=scenario.overrides)


def _replace_key(sc: Scenario, key: str, value: Any) -> Scenario:
    parts = _split_key(key)
    _check_document(value, key, len(parts))
    base = {k: v for k, v in sc.raw.items() if k != "sweep"}
    raw = _with_path(base, parts, value, key)
    top = parts[0]
    if top in _TABLES and len(parts) == 2:
        new = dataclasses.replace(sc, **{top: _build(_TABLES[top], raw[top], top)}, raw=raw, sweep=None)
    elif top == "strategy" and len(parts) == 3 and parts[1] in _STRATEGY_TABLES:
        group = _build(_STRATEGY_TABLES[parts[1]], raw[top][parts[1]], f"strategy.{parts[1]}")
        config = _wrap("strategy.", lambda: dataclasses.replace(sc.strategy, **{parts[1]: group}))
        new = dataclasses.replace(sc, strategy=config, raw=raw, sweep=None)
    else:
        return dataclasses.replace(_scenario_core(raw, sc.source), overrides=sc.overrides)
    _check_consistency(new)
    return new


def scenario_parameters(scenario: Scenario) -> dict:
    """Every field of the scenario's tables, defaults included, as plain TOML-like values."""
    out = {"name": scenario.name, "description": scenario.description, "seed": scenario.seed}
    for key in (*_TABLES, "strategy"):
        out[key] = dataclasses.asdict(getattr(scenario, key))
    out["strategy_tables"] = _deepcopy(scenario.strategy_tables)
    if scenario.sweep is not None:
        out["sweep"] = dataclasses.asdict(scenario.sweep)
    return out


def parse_override(text: str) -> tuple[str, Any]:
    """``key=value`` from the command line; the value is read as TOML (numbers, strings, booleans)."""
    if "=" not in text:
        raise ScenarioError(f"--set {_show(text)}: expected KEY=VALUE, e.g. force.profile=\"sine\"")
    key, value = text.split("=", 1)
    key = key.strip()
    _split_key(key, f"--set {_show(key)}")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except RecursionError:
        raise ScenarioError(f"--set {key}: the value is nested deeper than {NESTING_MAX} levels") from None
    except (tomllib.TOMLDecodeError, ValueError):
        parsed = value.strip()  # a bare word: take it as a string
    return key, parsed


def _read_merged(path: Path, seen: tuple[Path, ...]) -> dict:
    if len(seen) > EXTENDS_DEPTH_MAX:
        raise ScenarioError(f"{path}: the scenario.extends chain is longer than {EXTENDS_DEPTH_MAX} files")
    return _extend(path, _read_toml(path), seen)


def _extend(path: Path, data: dict, seen: tuple[Path, ...] = ()) -> dict:
    """The tables ``data`` of the file ``path`` over those of the scenario it ``extends`` (if any)."""
    head = data.get("scenario", {})
    parent = head.get("extends") if isinstance(head, dict) else None
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ScenarioError(f"{path}: scenario.extends must be a file name (string)")
    try:
        parent_path = (path.parent / parent).resolve()
    except (OSError, RuntimeError, ValueError) as exc:  # a symlink loop, a NUL byte
        raise ScenarioError(f"{path}: scenario.extends = {_show(parent)} is not a usable path ({exc})") from None
    if parent_path in seen or parent_path == path.resolve():
        raise ScenarioError(f"{path}: scenario.extends = {_show(parent)} makes a cycle")
    base = _read_merged(parent_path, (*seen, path.resolve()))
    base.get("scenario", {}).pop("name", None)
    base.get("scenario", {}).pop("description", None)
    base.pop("sweep", None)
    merged = _merge(base, data)
    merged["scenario"].pop("extends", None)
    return merged


def _read_toml(path: Path) -> dict:
    """One file, parsed, within :data:`FILE_SIZE_MAX` and :data:`NESTING_MAX`; errors name the file."""
    try:
        if not path.is_file():
            raise ScenarioError(f"{path}: scenario file not found")
        size = path.stat().st_size
        if size > FILE_SIZE_MAX:
            raise ScenarioError(f"{path}: {size} bytes; allowed: a scenario file of at most {FILE_SIZE_MAX} bytes")
        with path.open("rb") as fh:
            blob = fh.read(FILE_SIZE_MAX + 1)
    except ScenarioError:
        raise
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        raise ScenarioError(f"{path}: cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    if len(blob) > FILE_SIZE_MAX:
        raise ScenarioError(f"{path}: allowed: a scenario file of at most {FILE_SIZE_MAX} bytes")
    if blob.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ScenarioError(f"{path}: UTF-16 text (its byte-order mark); scenario files are UTF-8 TOML: save it as UTF-8")
    try:
        text = blob.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {exc.start}); scenario files are UTF-8 TOML") from None
    text = text.removeprefix("\ufeff")  # a byte-order mark some editors write: not part of the TOML
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise ScenarioError(f"{path}: nested deeper than {NESTING_MAX} levels") from None
    except (tomllib.TOMLDecodeError, ValueError) as exc:  # ValueError: an integer of over 4300 digits
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    if not data:
        raise ScenarioError(f"{path}: an empty scenario file (no keys); expected at least a [scenario] table")
    try:
        _check_document(data, "", 0)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    return data


def _check_document(node: Any, where: str, depth: int) -> None:
    """Bounds on a TOML value, iteratively: nesting, key and string lengths, array sizes, 64-bit
    integers; no dates or times (a scenario has none)."""
    stack = [(node, where, depth)]
    while stack:
        value, path, level = stack.pop()
        if isinstance(value, dict | list) and level >= NESTING_MAX + 1:
            raise ScenarioError(f"{path or 'scenario'}: nested deeper than {NESTING_MAX} levels; allowed: {NESTING_MAX}")
        if isinstance(value, dict):
            for key, item in value.items():
                if not isinstance(key, str) or len(key) > KEY_MAX or not key.isprintable():
                    raise ScenarioError(
                        f"{path + '.' if path else ''}{_show_key(key)}: a key is at most {KEY_MAX} printable characters"
                    )
                stack.append((item, f"{path}.{key}" if path else key, level + 1))
        elif isinstance(value, list):
            if len(value) > ARRAY_MAX:
                raise ScenarioError(f"{path}: {len(value)} items; allowed: at most {ARRAY_MAX}")
            stack.extend((item, f"{path}[{i}]", level + 1) for i, item in enumerate(value))
        elif isinstance(value, str):
            if len(value) > STRING_MAX:
                raise ScenarioError(f"{path}: a string of {len(value)} characters; allowed: at most {STRING_MAX}")
        elif isinstance(value, bool | float):
            pass
        elif isinstance(value, int):
            if abs(value) > INTEGER_MAX:
                raise ScenarioError(f"{path} = {_show(value)}: allowed: integers of 64 bits (|n| <= 2^63 - 1)")
        else:
            raise ScenarioError(f"{path} = {_show(value)}: a {type(value).__name__} is not a scenario value")


def _merge(base: dict, top: dict) -> dict:
    """A copy of ``base`` with the tables of ``top`` merged in, key by key (``extends``)."""
    out = _deepcopy(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = _deepcopy(value)
    return out


def _deepcopy(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _deepcopy(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_deepcopy(v) for v in d]
    return d


def _split_key(key: str, where: str | None = None) -> list[str]:
    parts = key.split(".")
    if len(parts) < 2 or not all(parts) or len(parts) > NESTING_MAX or any(len(p) > KEY_MAX for p in parts):
        raise ScenarioError(
            f"{where or _show_key(key)}: expected a dotted key such as force.profile or strategy.fractional.alpha"
        )
    return parts


def _set_dotted(raw: dict, key: str, value: Any) -> None:
    """Set the dotted ``key`` (``force.profile``) of the merged tables ``raw`` to ``value``."""
    parts = _split_key(key)
    node = raw
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ScenarioError(f"{_show_key(key)}: {_show_key(part)} is not a table")
    node[parts[-1]] = value


def _with_path(raw: dict, parts: list[str], value: Any, key: str) -> dict:
    """A copy of ``raw`` with ``parts`` set to ``value``: only the tables on the path are copied."""
    out = dict(raw)
    node = out
    for part in parts[:-1]:
        child = node.get(part, {})
        if not isinstance(child, dict):
            raise ScenarioError(f"{_show_key(key)}: {_show_key(part)} is not a table")
        node[part] = child = dict(child)
        node = child
    node[parts[-1]] = value
    return out


def _show(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (error messages echo what they refuse)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 5] + "...'" if isinstance(value, str) else text[:limit] + "..."


def _show_key(key: Any) -> str:
    """A key as it reads in a dotted path (quoted when it is not a bare TOML key)."""
    if isinstance(key, str) and key and len(key) <= KEY_MAX and all(c.isalnum() or c in "-_" for c in key):
        return key
    return _show(key, 40)


def _require_table(path: str, value: Any) -> None:
    if not isinstance(value, dict):
        raise ScenarioError(f"{path}: expected a table, got {type(value).__name__}")


def _reject_unknown(path: str, table: dict, allowed: tuple[str, ...]) -> None:
    for key in table:
        if key not in allowed:
            where = f"{path}.{_show_key(key)}" if path else _show_key(key)
            raise ScenarioError(f"{where}: unknown key; allowed: {', '.join(allowed)}")


def _expect_type(path: str, value: Any, kind: type) -> None:
    if kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) <= 1e308
        label = "a number"
    elif kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
        label = "an integer"
    elif kind is bool:
        ok = isinstance(value, bool)
        label = "true or false"
    else:
        ok = isinstance(value, kind)
        label = "a string" if kind is str else kind.__name__
    if not ok:
        raise ScenarioError(f"{path} = {_show(value)}: expected {label}")


def _wrap(prefix: str, fn):
    try:
        return fn()
    except ScenarioError:
        raise
    except ValueError as exc:
        raise ScenarioError(f"{prefix}{exc}") from None


@functools.cache
def _hints(cls: type) -> tuple[dict, tuple[str, ...]]:
    return typing.get_type_hints(cls), tuple(f.name for f in dataclasses.fields(cls))


def _build(cls: type, table: Any, path: str):
    _require_table(path, table)
    hints, fields = _hints(cls)
    _reject_unknown(path, table, fields)
    kwargs = {}
    for key, value in table.items():
        kind = hints[key]
        _expect_type(f"{path}.{key}", value, kind if kind in (float, int, bool, str) else object)
        kwargs[key] = float(value) if kind is float else value
    return _wrap(f"{path}.", lambda: cls(**kwargs))


def _build_sweep(table: Any) -> SweepParams:
    _require_table("sweep", table)
    _reject_unknown("sweep", table, ("strategy", "parameter", "values", "include"))
    for key in ("strategy", "parameter", "values"):
        if key not in table:
            raise ScenarioError(f"sweep.{key}: required")
    _expect_type("sweep.strategy", table["strategy"], str)
    _expect_type("sweep.parameter", table["parameter"], str)
    _split_key(table["parameter"], f"sweep.parameter = {_show(table['parameter'])}")
    _wrap("sweep.", lambda: resolve(table["strategy"]))
    values = table["values"]
    if not isinstance(values, list) or not values:
        raise ScenarioError("sweep.values: expected a non-empty list of numbers")
    if len(values) > SWEEP_VALUES_MAX:
        raise ScenarioError(f"sweep.values: {len(values)} values; allowed: at most {SWEEP_VALUES_MAX}")
    for i, v in enumerate(values):
        _expect_type(f"sweep.values[{i}]", v, float)
    include = table.get("include", [])
    if not isinstance(include, list):
        raise ScenarioError("sweep.include: expected a list of strategy names")
    for s in include:
        _expect_type("sweep.include[]", s, str)
        _wrap("sweep.include: ", lambda s=s: resolve(s))
    return SweepParams(table["strategy"], table["parameter"], tuple(float(v) for v in values), tuple(include))


read_toml = _read_toml
"""Public names of the file and table helpers, for readers of other TOML files built on scenarios
(studies): the same bounds (file size, nesting, ``extends`` depth and cycles) and one-line errors."""
extend_tables = _extend
copy_tables = _deepcopy
set_dotted = _set_dotted
