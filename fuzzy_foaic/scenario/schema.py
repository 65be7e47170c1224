"""Scenarios: TOML files in ``scenarios/``, validated on load into frozen dataclasses.

A scenario file has the tables ``[scenario]`` (name, description, seed,
optional ``extends``), ``[timing]``, ``[surface]``, ``[force]``, ``[plant]``,
``[sensor]``, ``[path]`` (arms) and ``[strategy.impedance]``, ``[strategy.fractional]``,
``[strategy.adaptive]``, ``[strategy.fuzzy]``, ``[strategy.pre_pid]``, plus an
optional ``[sweep]``. ``extends = "other.toml"`` (relative to the file) starts
from that scenario and overrides only the keys given. Every error is one
:class:`ScenarioError` line naming the key and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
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
    """A malformed or inconsistent scenario: one line naming the key and the allowed values."""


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
        check_range("period_s", self.period_s, 0.0, 1.0)
        check_range("physics_dt_s", self.physics_dt_s, 0.0, self.period_s, hi_open=False)
        check_range("duration_s", self.duration_s, 0.0, 3600.0, hi_open=False)
        check_range("contact_stage_s", self.contact_stage_s, 0.0, self.duration_s)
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

    def __post_init__(self) -> None:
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
    """A contact force beyond this [N] counts as divergence: the run stops and is reported unstable."""

    def __post_init__(self) -> None:
        check_choice("model", self.model, PLANTS)
        check_range("model_mass_scale", self.model_mass_scale, 0.0, 10.0)
        check_range("kp", self.kp, 0.0, 1e8)
        check_range("kd", self.kd, 0.0, 1e5, lo_open=False)
        check_range("coulomb_friction_scale", self.coulomb_friction_scale, 0.0, 100.0, lo_open=False, hi_open=False)
        check_range("force_limit_n", self.force_limit_n, 0.0, 1e7)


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

    def __post_init__(self) -> None:
        check_range("noise_std_n", self.noise_std_n, 0.0, 1e3, lo_open=False)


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


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Load and validate a scenario file; ``overrides`` maps dotted keys to values (``--set``)."""
    path = Path(path)
    raw = _read_merged(path, seen=())
    for key, value in (overrides or {}).items():
        _set_dotted(raw, key, value)
    scenario = scenario_from_dict(raw, source=str(path))
    return dataclasses.replace(scenario, overrides=dict(overrides or {}))


def scenario_from_dict(raw: dict, source: str = "") -> Scenario:
    """Validate merged TOML tables into a :class:`Scenario`."""
    if not isinstance(raw, dict):
        raise ScenarioError("scenario: expected a table")
    allowed_top = ("scenario", *(_TABLES), "strategy", "sweep")
    _reject_unknown("", raw, allowed_top)
    head = raw.get("scenario", {})
    _require_table("scenario", head)
    _reject_unknown("scenario", head, _SCENARIO_KEYS)
    name = head.get("name", Path(source).stem if source else "")
    _expect_type("scenario.name", name, str)
    if not name:
        raise ScenarioError("scenario.name: must be a non-empty string")
    description = head.get("description", "")
    _expect_type("scenario.description", description, str)
    seed = head.get("seed", 0)
    _expect_type("scenario.seed", seed, int)
    _wrap("scenario.", lambda: check_int("seed", seed, 0, 2**32 - 1))

    tables = {key: _build(cls, raw.get(key, {}), key) for key, cls in _TABLES.items()}
    timing: TimingParams = tables["timing"]

    strat_raw = raw.get("strategy", {})
    _require_table("strategy", strat_raw)
    for key, value in strat_raw.items():
        _require_table(f"strategy.{key}", value)
    imp_raw = strat_raw.get("impedance", {})
    if "period_s" in imp_raw:
        raise ScenarioError("strategy.impedance.period_s: not allowed here; set the control period in [timing] period_s")
    parts = {key: _build(cls, strat_raw.get(key, {}), f"strategy.{key}") for key, cls in _STRATEGY_TABLES.items()}
    strategy = StrategyConfig(**parts)
    strategy_tables = {k: v for k, v in strat_raw.items() if k not in GROUP_NAMES}
    for name in strategy_tables:
        if not all(c.isalnum() or c in "-_:." for c in name):
            raise ScenarioError(f"strategy.{name}: not a strategy name (letters, digits, '-', '_')")
    if strategy.fractional.operator == "oustaloup" and strategy.fractional.oustaloup_w_h >= math.pi / timing.period_s:
        raise ScenarioError(
            f"strategy.fractional.oustaloup_w_h = {strategy.fractional.oustaloup_w_h!r} is out of range: "
            f"allowed (0, {math.pi / timing.period_s:g}) rad/s (below the Nyquist rate pi / T)"
        )

    sweep = None
    if "sweep" in raw:
        sweep = _build_sweep(raw["sweep"])
        # every swept value must give a valid scenario
        for value in sweep.values:
            trial = _deepcopy(raw)
            del trial["sweep"]
            _set_dotted(trial, sweep.parameter, value)
            scenario_from_dict(trial, source)

    return Scenario(
        name=name,
        description=description,
        seed=seed,
        timing=timing,
        surface=tables["surface"],
        force=tables["force"],
        plant=tables["plant"],
        sensor=tables["sensor"],
        path=tables["path"],
        strategy=strategy,
        strategy_tables=strategy_tables,
        sweep=sweep,
        source=source,
        raw=raw,
    )


def with_override(scenario: Scenario, key: str, value: Any) -> Scenario:
    """The same scenario with one dotted key changed (validated again), without its sweep."""
    raw = _deepcopy(scenario.raw)
    raw.pop("sweep", None)
    _set_dotted(raw, key, value)
    return dataclasses.replace(scenario_from_dict(raw, scenario.source), overrides=scenario.overrides)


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
        raise ScenarioError(f"--set {text!r}: expected KEY=VALUE, e.g. force.profile=\"sine\"")
    key, value = text.split("=", 1)
    key = key.strip()
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()  # a bare word: take it as a string
    return key, parsed


def _read_merged(path: Path, seen: tuple[Path, ...]) -> dict:
    if not path.is_file():
        raise ScenarioError(f"{path}: scenario file not found")
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot be read ({exc.strerror})") from None
    head = data.get("scenario", {})
    parent = head.get("extends") if isinstance(head, dict) else None
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ScenarioError(f"{path}: scenario.extends must be a file name (string)")
    parent_path = (path.parent / parent).resolve()
    if parent_path in seen or parent_path == path.resolve():
        raise ScenarioError(f"{path}: scenario.extends = {parent!r} makes a cycle")
    base = _read_merged(parent_path, (*seen, path.resolve()))
    base.get("scenario", {}).pop("name", None)
    base.get("scenario", {}).pop("description", None)
    base.pop("sweep", None)
    merged = _merge(base, data)
    merged["scenario"].pop("extends", None)
    return merged


def _merge(base: dict, top: dict) -> dict:
    out = _deepcopy(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _deepcopy(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _deepcopy(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_deepcopy(v) for v in d]
    return d


def _set_dotted(raw: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    if len(parts) < 2 or not all(parts):
        raise ScenarioError(f"{key}: expected a dotted key such as force.profile or strategy.fractional.alpha")
    node = raw
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ScenarioError(f"{key}: {part} is not a table")
    node[parts[-1]] = value


def _require_table(path: str, value: Any) -> None:
    if not isinstance(value, dict):
        raise ScenarioError(f"{path}: expected a table, got {type(value).__name__}")


def _reject_unknown(path: str, table: dict, allowed: tuple[str, ...]) -> None:
    for key in table:
        if key not in allowed:
            where = f"{path}.{key}" if path else key
            raise ScenarioError(f"{where}: unknown key; allowed: {', '.join(allowed)}")


def _expect_type(path: str, value: Any, kind: type) -> None:
    if kind is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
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
        raise ScenarioError(f"{path} = {value!r}: expected {label}")


def _wrap(prefix: str, fn):
    try:
        return fn()
    except ScenarioError:
        raise
    except ValueError as exc:
        raise ScenarioError(f"{prefix}{exc}") from None


def _build(cls: type, table: Any, path: str):
    _require_table(path, table)
    hints = typing.get_type_hints(cls)
    fields = [f.name for f in dataclasses.fields(cls)]
    _reject_unknown(path, table, tuple(fields))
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
    _wrap("sweep.", lambda: resolve(table["strategy"]))
    values = table["values"]
    if not isinstance(values, list) or not values:
        raise ScenarioError("sweep.values: expected a non-empty list of numbers")
    for v in values:
        _expect_type("sweep.values[]", v, float)
    include = table.get("include", [])
    if not isinstance(include, list):
        raise ScenarioError("sweep.include: expected a list of strategy names")
    for s in include:
        _expect_type("sweep.include[]", s, str)
        _wrap("sweep.include: ", lambda s=s: resolve(s))
    return SweepParams(table["strategy"], table["parameter"], tuple(float(v) for v in values), tuple(include))
