"""Study files: a scenario (it ``extends`` one) plus ``[study]`` and ``[study.vary]``.

.. code-block:: toml

    [scenario]
    extends = "../onedof-constant.toml"
    name = "onedof-robustness"

    [study]
    samples = 256          # N (with "saltelli": the base sample, N (D + 2) rows in all)
    seed = 0
    sampler = "sobol"      # sobol | lhs | random (scipy.stats.qmc) | saltelli (Sobol indices) | morris
    strategies = ["io-aic", "fuzzy-fo-aic"]   # optional (default: the six built-ins)

    [study.vary]
    "surface.location_error_m" = { uniform = [-0.005, -0.0005] }
    "surface.stiffness_n_per_m" = { loguniform = [1000.0, 20000.0] }
    "plant.model_mass_scale" = { normal = [0.9, 0.05], bounds = [0.5, 1.3] }
    "force.profile" = { choice = ["constant", "sine"] }

Any scalar scenario key can vary; each is validated like ``--set`` (the ends of
its range, or every choice, applied to the scenario) when the file is read. Before
any run, the plan (:func:`~fuzzy_foaic.study.plan.make_plan`) checks each key's
smallest and largest drawn value alone on the scenario and builds sample 0's
scenario; every sample's scenario (the keys together, every strategy's parameters
on it) is built and validated when its batch runs, and a bad one stops the study.
Errors are one :class:`~fuzzy_foaic.scenario.ScenarioError` line naming the key
(and the sample).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scipy.special import ndtr, ndtri

from .._check import check_choice, check_int, did_you_mean
from ..bench.construct import distinct_strategies
from ..control.registry import builtin_names, resolve
from ..scenario import Scenario, ScenarioError, check_input_path, scenario_from_dict, with_override
from ..scenario.schema import extend_tables, read_toml, set_dotted

SAMPLERS = ("sobol", "lhs", "random", "saltelli", "morris")
KINDS = ("uniform", "loguniform", "normal", "choice")
MAX_SAMPLES = 1 << 16
"""The largest ``N`` (``study.samples``, ``--samples``)."""

MAX_ROWS = 1 << 16
"""The most sample rows a study plans: ``N``, or the design's ``N (D + 2)`` (Saltelli) and
``N (D + 1)`` (Morris) for ``D`` varied keys. The plan holds them as numbers (``D`` floats a row:
7 MB for 14 keys at the bound, planned in seconds); each row's scenario is built where it runs
(about 3 ms on a 2-core machine, :mod:`~fuzzy_foaic.study.plan`)."""


@dataclass(frozen=True)
class Distribution:
    """How one scenario key varies: a map from a unit sample ``u`` in [0, 1) to a value."""

    key: str
    """The dotted scenario key (e.g. ``surface.location_error_m``)."""
    kind: str
    """``uniform`` [a, b], ``loguniform`` [a, b] (0 < a), ``normal`` [mean, std] (optionally
    truncated to ``bounds``), or ``choice`` [v1, v2, ...] (equal probabilities)."""
    args: tuple
    bounds: tuple[float, float] | None = None
    """Truncation of a normal distribution [lo, hi] (same unit as the key)."""

    def value(self, u: float) -> Any:
        """The value for the unit sample ``u`` (inverse CDF)."""
        u = min(max(float(u), 0.0), 1.0)
        if self.kind == "uniform":
            a, b = self.args
            return a + u * (b - a)
        if self.kind == "loguniform":
            a, b = self.args
            return math.exp(math.log(a) + u * (math.log(b) - math.log(a)))
        if self.kind == "normal":
            mean, std = self.args
            lo_p, hi_p = 0.0, 1.0
            if self.bounds is not None:
                lo_p, hi_p = float(ndtr((self.bounds[0] - mean) / std)), float(ndtr((self.bounds[1] - mean) / std))
            p = lo_p + u * (hi_p - lo_p)
            p = min(max(p, 1e-12), 1.0 - 1e-12)
            x = mean + std * float(ndtri(p))
            if self.bounds is not None:
                x = min(max(x, self.bounds[0]), self.bounds[1])
            return x
        options = self.args
        return options[min(int(u * len(options)), len(options) - 1)]

    def probes(self) -> list:
        """Values that must all be valid for the key (checked when the study is read)."""
        if self.kind in ("uniform", "loguniform"):
            return [self.args[0], self.args[1]]
        if self.kind == "normal":
            return [self.args[0], *(self.bounds or ())]
        return list(self.args)

    def describe(self) -> str:
        if self.kind == "normal" and self.bounds is not None:
            return f"normal(mean {self.args[0]:g}, std {self.args[1]:g}) in [{self.bounds[0]:g}, {self.bounds[1]:g}]"
        if self.kind == "choice":
            return "choice of " + ", ".join(toml_repr(v) for v in self.args)
        return f"{self.kind}({self.args[0]:g}, {self.args[1]:g})"


@dataclass(frozen=True)
class StudyParams:
    """The ``[study]`` table."""

    samples: int
    """``N``: samples of the varied keys; every strategy runs on the same ``N`` (paired)."""
    seed: int = 0
    """Seed of the sampler and of every run's seed (derived from it and the sample index)."""
    sampler: str = "sobol"
    """``sobol`` (scrambled), ``lhs``, ``random`` (scipy.stats.qmc), ``saltelli`` (SALib's
    Sobol-index design: ``N (D + 2)`` rows for ``D`` varied keys) or ``morris`` (``N`` Morris
    trajectories, ``N (D + 1)`` rows: elementary effects, a cheap screening)."""
    strategies: tuple[str, ...] = ()
    """Strategies compared (default: the six built-ins)."""

    def __post_init__(self) -> None:
        check_int("samples", self.samples, 2, MAX_SAMPLES)
        check_int("seed", self.seed, 0, 2**32 - 1)
        check_choice("sampler", self.sampler, SAMPLERS)
        if self.sampler in ("sobol", "saltelli") and self.samples & (self.samples - 1):
            raise ValueError(
                f"samples = {self.samples} is not allowed with sampler = {self.sampler!r}: "
                "a Sobol sequence needs a power of 2 (e.g. 64, 128, 256)"
            )


@dataclass(frozen=True)
class Study:
    """A validated study: the base scenario, the ``[study]`` table and the varied keys."""

    name: str
    scenario: Scenario
    params: StudyParams
    vary: tuple[Distribution, ...]
    source: str = ""
    raw_study: dict | None = None
    """The ``[study]`` table as read (for the results' metadata)."""

    @property
    def strategies(self) -> tuple[str, ...]:
        return self.params.strategies or tuple(builtin_names())

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(d.key for d in self.vary)


def load_study(
    path: str | Path,
    samples: int | None = None,
    strategies: list[str] | None = None,
    overrides: dict[str, Any] | None = None,
    sampler: str | None = None,
    seed: int | None = None,
) -> Study:
    """Read and validate a study file; ``samples``, ``strategies``, ``sampler`` and ``seed`` override
    ``[study]`` (the command's ``--samples`` ...), ``overrides`` (dotted key -> value, as ``--set``) the
    base scenario."""
    path = check_input_path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: study file not found")
    data = read_toml(path)
    if "sweep" in data:
        raise ScenarioError("sweep: not allowed in a study file (vary the key in [study.vary] instead)")
    if not isinstance(data.get("study", {}), dict):
        raise ScenarioError("study: expected a table")
    raw = extend_tables(path, data)  # a study it extends: its [study] and [study.vary] under this file's
    if "study" not in raw:
        raise ScenarioError(
            f"{path}: no [study] table (a study file is a scenario plus [study] and [study.vary], or extends a study)"
        )
    table = raw.pop("study")
    for key, value in (overrides or {}).items():
        set_dotted(raw, key, value)
    scenario = scenario_from_dict(raw, source=str(path))
    given = {k: v for k, v in (("sampler", sampler), ("seed", seed)) if v is not None}
    params = _study_params({**table, **given}, samples, strategies, tuple(given))
    vary = _distributions(table.get("vary"), scenario)
    check_rows(params, len(vary), "--samples" if samples is not None else "study.samples")
    return Study(scenario.name, scenario, params, vary, str(path), {k: v for k, v in table.items()})


def check_rows(params: StudyParams, keys: int, field: str) -> int:
    """The sample rows of the design (:data:`MAX_ROWS`); a one-line :class:`ScenarioError`
    naming ``field`` beyond the bound."""
    n = params.samples
    extra = {"saltelli": keys + 2, "morris": keys + 1}.get(params.sampler)
    rows = n * extra if extra else n
    if rows > MAX_ROWS:
        design = f" = {n} x ({keys} varied keys + {extra - keys})" if extra else ""
        raise ScenarioError(
            f"{field} = {n}: {rows} sample rows{design} with sampler = {params.sampler!r}; "
            f"allowed: at most {MAX_ROWS} rows (N <= {_largest_n(params.sampler, MAX_ROWS // (extra or 1))})"
        )
    return rows


def _largest_n(sampler: str, n: int) -> int:
    """The largest allowed ``N`` up to ``n`` (a power of 2 for the Sobol designs)."""
    return 1 << (n.bit_length() - 1) if sampler in ("sobol", "saltelli") else n


def _study_params(table: dict, samples: int | None, strategies: list[str] | None, given: tuple[str, ...] = ()) -> StudyParams:
    """The ``[study]`` table's parameters; ``given``: the keys the command line set (an error on one
    of them names its option, ``--seed``)."""
    allowed = ("samples", "seed", "sampler", "strategies", "vary")
    for key in table:
        if key not in allowed:
            raise ScenarioError(f"study.{key}: unknown key; allowed: {', '.join(allowed)}{did_you_mean(key, allowed)}")
    n = samples if samples is not None else table.get("samples")
    if n is None:
        raise ScenarioError("study.samples: required (the number of samples N)")
    names = table.get("strategies", [])
    if not isinstance(names, list) or not all(isinstance(s, str) for s in names):
        raise ScenarioError("study.strategies: expected a list of strategy names")
    if strategies:
        names = list(strategies)
    for s in names:
        try:
            resolve(s)
        except Exception as exc:  # StrategyError with the known names
            if strategies:  # the user's --strategy: its own line (--strategy mod:attr: cannot import ...)
                raise
            raise ScenarioError(f"study.strategies: {exc}") from None
    if len(set(names)) != len(names):
        raise ScenarioError(f"study.strategies: a strategy is named twice in {names}")
    distinct_strategies(names, "--strategy" if strategies else "study.strategies")  # one name, one controller
    try:
        return StudyParams(n, table.get("seed", 0), table.get("sampler", "sobol"), tuple(names))
    except ValueError as exc:
        text = str(exc)
        if samples is not None and text.startswith("samples ") or text.split(" ")[0] in given:  # --samples N, ...
            raise ScenarioError(f"--{text}") from None
        raise ScenarioError(f"study.{text}") from None


def _distributions(vary: Any, scenario: Scenario) -> tuple[Distribution, ...]:
    if not isinstance(vary, dict) or not vary:
        raise ScenarioError('study.vary: required, a table of dotted keys, e.g. "sensor.noise_std_n" = { uniform = [0.0, 0.3] }')
    out = []
    for key, spec in vary.items():
        where = f'study.vary."{key}"'
        parts = key.split(".")
        if len(parts) < 2 or not all(parts):
            raise ScenarioError(f"{where}: expected a dotted scenario key such as surface.location_error_m")
        if parts[0] in ("scenario", "study", "sweep"):
            raise ScenarioError(f"{where}: {parts[0]}.* cannot vary (each run's seed derives from study.seed)")
        dist = _distribution(key, spec, where)
        for value in dist.probes():
            try:
                with_override(scenario, key, value)
            except ScenarioError as exc:
                raise ScenarioError(f"{where}: {exc}") from None
        out.append(dist)
    return tuple(out)


def _distribution(key: str, spec: Any, where: str) -> Distribution:
    if not isinstance(spec, dict):
        raise ScenarioError(f"{where}: expected a table such as {{ uniform = [lo, hi] }}")
    kinds = [k for k in spec if k in KINDS]
    extra = [k for k in spec if k not in (*KINDS, "bounds")]
    if len(kinds) != 1 or extra:
        raise ScenarioError(f"{where}: expected exactly one of {', '.join(KINDS)} (and bounds for normal), got {sorted(spec)}")
    kind = kinds[0]
    args = spec[kind]
    if "bounds" in spec and kind != "normal":
        raise ScenarioError(f"{where}: bounds only truncates a normal distribution")
    if not isinstance(args, list):
        raise ScenarioError(f"{where}.{kind}: expected a list")
    if kind == "choice":
        if len(args) < 2 or not all(isinstance(v, (bool, int, float, str)) for v in args):
            raise ScenarioError(f"{where}.choice: expected a list of two or more numbers, strings or booleans")
        if len({(type(v), v) for v in args}) != len(args):
            raise ScenarioError(f"{where}.choice: a value is listed twice")
        return Distribution(key, kind, tuple(args))
    if len(args) != 2 or not all(_is_number(v) for v in args):
        names = {"normal": "[mean, std]"}.get(kind, "[lo, hi]")
        raise ScenarioError(f"{where}.{kind}: expected two numbers {names}")
    a, b = float(args[0]), float(args[1])
    if kind in ("uniform", "loguniform") and not a < b:
        raise ScenarioError(f"{where}.{kind} = {args}: expected lo < hi")
    if kind == "loguniform" and not a > 0.0:
        raise ScenarioError(f"{where}.loguniform = {args}: expected 0 < lo < hi")
    bounds = None
    if kind == "normal":
        if not b > 0.0:
            raise ScenarioError(f"{where}.normal = {args}: expected std > 0")
        if "bounds" in spec:
            bnd = spec["bounds"]
            if not isinstance(bnd, list) or len(bnd) != 2 or not all(_is_number(v) for v in bnd) or not bnd[0] < bnd[1]:
                raise ScenarioError(f"{where}.bounds: expected two numbers [lo, hi] with lo < hi")
            bounds = (float(bnd[0]), float(bnd[1]))
            if not bounds[0] <= a <= bounds[1]:
                raise ScenarioError(f"{where}.bounds = {bnd}: the mean {a:g} must lie inside")
    return Distribution(key, kind, (a, b), bounds)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def toml_repr(v: Any) -> str:
    """A varied value as TOML shows it: ``true``, ``"paper"``, ``0.004``."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    return f"{v:g}"
