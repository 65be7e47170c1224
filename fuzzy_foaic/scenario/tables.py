"""Scenario tables: the frozen dataclasses of ``[timing]``, ``[surface]``, ``[force]``, ``[plant]``,
``[path]``, ``[sensor]``, ``[sweep]`` and the whole :class:`Scenario`, each checking its own values."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .._check import check_choice, check_int, check_range
from ..control.builtin_laws import StrategyConfig
from .bounds import CONTROL_PERIODS_MAX, PHYSICS_DT_MIN_S, PHYSICS_STEPS_MAX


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
        object.__setattr__(self, "freeform_heights_m", height_grid(self.freeform_heights_m, self.shape == "freeform"))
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


def height_grid(value, required: bool) -> tuple:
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
APPROACHES = ("step", "ramp", "guarded")
"""``plant.approach``: how the reference gets from the start to ``x_r`` (``guarded``: to first contact)."""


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
    contact_lost_max_fraction: float = 0.1
    """Largest share of the tracking stage (``timing.duration_s - timing.contact_stage_s``) tolerated
    out of contact, all breaks together: once the periods without contact force there add up to
    more than this share of the stage, the run stops (``stable = false``, ``stop_reason =
    "contact_lost: ..."``), however short each break (a chattering law). 1 turns it off. The
    default 0.1: while out of contact the error is the whole ``f_d``, so a run out of contact a
    share ``p`` of the stage has an rms error of at least ``sqrt(p) min(f_d)`` (32 % at 0.1), beyond
    any law that tracks (docs/conventions.md)."""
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
    start_offset_m: float = 0.0
    """Start condition: the tool starts at rest this far [m] behind ``x_r`` (the estimated surface)
    along the normal, i.e. at ``x_r - start_offset_m``; 0: at ``x_r`` (the paper's runs as read here)."""
    approach: str = "step"
    """How the reference gets from the start to ``x_r``: ``step`` (it is ``x_r`` from ``t = 0``; the
    inner loop's step response carries the tool in) or ``ramp`` (it moves from the start towards the
    surface at ``approach_speed_m_s`` until it reaches ``x_r``); the strategy's offset adds to it
    from ``t = 0``. ``guarded``: under position control alone, the reference moves from the start
    at ``approach_speed_m_s`` (past ``x_r`` if need be) until the measured force exceeds
    ``contact_threshold_n``; then the strategy takes over from its reset state, its offset added to
    the reference where it stopped, and the contact stage and the metrics count from that
    handover (fuzzy_foaic.bench.approach, docs/conventions.md)."""
    approach_speed_m_s: float = 0.01
    """The ``ramp``'s and the ``guarded`` approach's speed [m/s] (unused by ``step``)."""
    contact_threshold_n: float = 2.0
    """The ``guarded`` approach hands over once the force the controller sees exceeds this [N]
    (unused by ``step`` and ``ramp``). The default 2 N is well above a sensor's noise (6.7 standard
    deviations of 0.3 N) and well below a polishing force of 10 N."""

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
        check_range("contact_lost_max_fraction", self.contact_lost_max_fraction, 0.0, 1.0, hi_open=False)
        check_range("force_guard_n", self.force_guard_n, 0.0, self.force_limit_n, lo_open=False)
        check_range("force_guard_release_fraction", self.force_guard_release_fraction, 0.0, 1.0)
        check_range("force_guard_retract_m_s", self.force_guard_retract_m_s, 0.0, 10.0)
        check_range("start_offset_m", self.start_offset_m, 0.0, 0.1, lo_open=False, hi_open=False)
        check_choice("approach", self.approach, APPROACHES)
        check_range("approach_speed_m_s", self.approach_speed_m_s, 0.0, 1.0, hi_open=False)
        check_range("contact_threshold_n", self.contact_threshold_n, 0.0, self.force_limit_n)

    @property
    def ramped(self) -> bool:
        """The reference ramps in (``approach = "ramp"`` from a start behind ``x_r``)."""
        return self.approach == "ramp" and self.start_offset_m > 0.0

    def approach_left_m(self, t: float) -> float:
        """How far [m] the reference is still behind ``x_r`` at ``t`` [s]: ``max(0, d - v t)`` for a
        ramp (``d = start_offset_m``, ``v = approach_speed_m_s``), 0 for a step."""
        if not self.ramped:
            return 0.0
        return max(0.0, self.start_offset_m - self.approach_speed_m_s * t)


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
    ``Params`` when a run of it is planned (:func:`fuzzy_foaic.bench.construct.build_strategy`)."""
    sweep: SweepParams | None = None
    source: str = ""
    """The file it was loaded from."""
    overrides: dict = field(default_factory=dict, compare=False)
    """The ``--set`` overrides applied on load (dotted key -> value)."""
    raw: dict = field(default_factory=dict, compare=False, repr=False)
    """The merged TOML tables (for re-applying overrides and for the results' metadata)."""
    checked: bool = field(default=False, init=False, compare=False, repr=False)
    """Whether the scenario was built by the loader (:func:`~fuzzy_foaic.scenario.load_scenario`,
    :func:`~fuzzy_foaic.scenario.scenario_from_dict`, :meth:`with_values`), its tables checked
    together and ``raw`` in step with them. A scenario made otherwise (``Scenario(...)``,
    ``dataclasses.replace``) is not: the runs validate it as loading does, and :meth:`with_values`
    starts from its tables, not from a ``raw`` that may be out of step. ``Scenario.with_values``
    (:func:`fuzzy_foaic.scenario.with_values`, attached by :mod:`.schema`) is the checked way to
    change one."""

    def desired_force(self, t: float) -> float:
        return self.force.desired(t, self.timing.contact_stage_s)
