"""Samples of a study: unit samples from ``scipy.stats.qmc`` (or SALib's Saltelli design),
mapped through each key's inverse CDF, and one scenario per sample.

A study's samples are numbers (:class:`Samples`: the unit design and the run seeds, a few bytes
per key and row); each sample's scenario is built and validated by :func:`build_scenario` only
when its runs start, and let go after them, so that planning a study of 65 536 rows costs
seconds and megabytes, not a scenario per row.

Every strategy runs on the SAME samples and the same per-run seed (common random
numbers: the comparison between strategies is paired, sample by sample).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
from scipy.stats import qmc

from ..bench.construct import strategy_kwargs
from ..scenario import Scenario, ScenarioError, TimingParams, scenario_from_dict, with_override
from ..scenario.schema import copy_tables, set_dotted
from .spec import Study

MORRIS_LEVELS = 4
"""Grid levels of the Morris design (SALib's default; the step is 2/3 of the range)."""


def unit_samples(n: int, dims: int, sampler: str, seed: int) -> np.ndarray:
    """``(rows, dims)`` points in the unit cube [0, 1)^dims.

    ``sobol``: scrambled Sobol (``n`` a power of 2); ``lhs``: Latin hypercube;
    ``random``: independent uniform; ``saltelli``: SALib's Sobol-index design on
    the unit cube, ``n (dims + 2)`` rows (first-order and total indices); ``morris``:
    ``n`` Morris trajectories of ``dims + 1`` points on a 4-level grid (elementary effects).
    """
    if sampler == "sobol":
        return qmc.Sobol(dims, scramble=True, rng=np.random.default_rng(seed)).random(n)
    if sampler == "lhs":
        return qmc.LatinHypercube(dims, rng=np.random.default_rng(seed)).random(n)
    if sampler == "random":
        return np.random.default_rng(seed).random((n, dims))
    if sampler == "saltelli":
        from SALib.sample import sobol as salib_sobol

        problem = unit_problem(dims)
        return salib_sobol.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)
    if sampler == "morris":
        from SALib.sample import morris as salib_morris

        return salib_morris.sample(unit_problem(dims), n, num_levels=MORRIS_LEVELS, seed=seed)
    raise ScenarioError(f"study.sampler = {sampler!r} is not allowed: choose one of sobol, lhs, random, saltelli, morris")


def unit_problem(dims: int, names: tuple[str, ...] | None = None) -> dict:
    """SALib's problem on the unit cube (the keys' distributions are applied afterwards)."""
    return {
        "num_vars": dims,
        "names": list(names) if names else [f"x{i}" for i in range(dims)],
        "bounds": [[0.0, 1.0]] * dims,
    }


def independent_rows(sampler: str, rows: int, dims: int) -> list[int]:
    """The sample indices that are independent draws: every row, except with ``saltelli``, where
    only the ``2 N`` base rows ``A`` and ``B`` are (SALib lays out each block as ``A``, the ``D``
    rows ``A_B^(i)`` that take column ``i`` from ``B``, then ``B``; the ``A_B`` rows reuse their
    columns). With ``morris``, the first point of each trajectory. Statistics with intervals use
    these; the sensitivity indices use every row."""
    if sampler == "saltelli":
        return [i for i in range(rows) if i % (dims + 2) in (0, dims + 1)]
    if sampler == "morris":  # each trajectory's first point
        return [i for i in range(rows) if i % (dims + 1) == 0]
    return list(range(rows))


def run_seed(study_seed: int, index: int) -> int:
    """Seed of sample ``index``'s runs (the sensor noise), the same for every strategy:
    a ``numpy.random.SeedSequence`` of ``(study seed, index)``, in [0, 2^32)."""
    return int(np.random.SeedSequence([study_seed, index]).generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class Sample:
    """One sample: its index, the values of the varied keys and the run seed (its scenario is
    :func:`build_scenario`'s, built when it runs)."""

    index: int
    values: dict[str, Any]
    seed: int


@dataclass(frozen=True)
class Base:
    """What every sample's scenario is built from: the study's merged tables, their source and
    the strategies whose parameters each sample must give (small; shared by a batch's samples)."""

    raw: dict
    source: str
    strategies: tuple[str, ...]


class Samples(Sequence[Sample]):
    """The study's samples, held as numbers: the unit design (``rows x keys`` floats) and the run
    seeds (derived from the study's seed and the index when asked). ``samples[i]`` maps row ``i``
    through each key's inverse CDF on demand; no scenario is built here (:func:`build_scenario`
    builds one sample's, when it runs)."""

    def __init__(self, study: Study) -> None:
        p = study.params
        self.vary = study.vary
        self.study_seed = p.seed
        self.unit = unit_samples(p.samples, len(study.vary), p.sampler, p.seed)
        self.base = Base(study.scenario.raw, study.scenario.source, tuple(study.strategies))

    @functools.cached_property
    def seeds(self) -> np.ndarray:
        """Every sample's run seed (:func:`run_seed`), computed when first asked (the table's column)."""
        return np.array([run_seed(self.study_seed, i) for i in range(len(self))], dtype=np.int64)

    def __len__(self) -> int:
        return len(self.unit)

    @overload
    def __getitem__(self, i: int) -> Sample: ...

    @overload
    def __getitem__(self, i: slice) -> list[Sample]: ...

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        if not -len(self) <= i < len(self):
            raise IndexError(f"sample {i} of {len(self)}")
        i %= len(self)
        row = self.unit[i]
        seed = int(self.seeds[i]) if "seeds" in self.__dict__ else run_seed(self.study_seed, i)
        return Sample(i, {d.key: d.value(row[j]) for j, d in enumerate(self.vary)}, seed)

    def draw(self, i: int) -> Draw:
        """Sample ``i`` with what builds its scenario (what a batch of runs carries to its worker)."""
        return Draw(self.base, self[i])

    def longest(self, indices: Iterable[int], timing: TimingParams) -> int:
        """The most control periods of the samples ``indices`` (:attr:`TimingParams.steps`) on the
        base scenario's ``timing``: that of every sample, unless ``timing.*`` keys vary; then each
        sample's timing table alone is built (a bad one is reported as :func:`build_scenario` does)."""
        varied = [(j, d) for j, d in enumerate(self.vary) if d.key.startswith("timing.")]
        if not varied:
            return timing.steps
        most = 0
        for i in set(indices):
            try:
                fields = {d.key.split(".", 1)[1]: float(d.value(self.unit[i, j])) for j, d in varied}
                most = max(most, dataclasses.replace(timing, **fields).steps)
            except (TypeError, ValueError):  # a bad timing table: the sample's own error line
                most = max(most, build_scenario(self.base, self[i]).timing.steps)
        return most

    def check_ranges(self, scenario: Scenario) -> None:
        """Each varied number's smallest and largest drawn value, applied alone to ``scenario`` (the
        base) as ``--set`` applies it: every inverse CDF is monotone, so these are the values of the
        smallest and largest unit sample of the key's column (an unbounded normal's tails included;
        the ends of each range and every choice are checked when the study is read). A bad one is
        one :class:`ScenarioError` line naming the sample and the key."""
        for j, d in enumerate(self.vary):
            if d.kind == "choice" or not len(self):
                continue
            col = self.unit[:, j]
            for which, i in (("smallest", int(np.argmin(col))), ("largest", int(np.argmax(col)))):
                try:
                    with_override(scenario, d.key, d.value(col[i]))
                except ScenarioError as exc:
                    raise ScenarioError(f"study sample {i}: {exc} (the {which} {d.key} drawn, {d.describe()})") from None

    def column(self, key: str) -> list:
        """The values of the varied ``key`` over every sample, in order."""
        j, d = next((j, d) for j, d in enumerate(self.vary) if d.key == key)
        return [d.value(u) for u in self.unit[:, j]]


@dataclass(frozen=True)
class Draw:
    """A sample and its :class:`Base`: its scenario, not built yet (:meth:`build`)."""

    base: Base
    sample: Sample

    def build(self, strategies: tuple[str, ...] | None = None) -> tuple[Scenario, dict[str, Any]]:
        """The sample's scenario and the validated ``Params`` of each of ``strategies`` on it (default:
        every strategy of the study): :func:`build_checked`."""
        return build_checked(self.base, self.sample, strategies)


def sample_values(study: Study) -> list[dict[str, Any]]:
    """The varied keys' values of every sample, in order (reproducible for a seed)."""
    return [s.values for s in Samples(study)]


def build_scenario(base: Base, sample: Sample, strategies: tuple[str, ...] | None = None) -> Scenario:
    """Sample ``sample``'s scenario, validated with the parameters of ``strategies`` on it (default:
    every strategy of the study): :func:`build_checked`'s scenario."""
    return build_checked(base, sample, strategies)[0]


def build_checked(
    base: Base, sample: Sample, strategies: tuple[str, ...] | None = None
) -> tuple[Scenario, dict[str, Any]]:
    """Sample ``sample``'s scenario and each of ``strategies``' validated ``Params`` on it (default:
    every strategy of the study; ``None`` for a factory without ``Params``), what its runs carry
    (:attr:`~fuzzy_foaic.bench.records.RunSpec.params`: not validated again); a bad one is one
    :class:`ScenarioError` line naming the sample and the field first, then its values."""
    raw = copy_tables(base.raw)
    for key, value in sample.values.items():
        set_dotted(raw, key, value)
    raw.setdefault("scenario", {})["seed"] = sample.seed
    try:
        scenario = scenario_from_dict(raw, base.source)
        params = {s: strategy_kwargs(s, scenario)[3] for s in (base.strategies if strategies is None else strategies)}
    except ScenarioError as exc:
        shown = ", ".join(f"{k} = {v!r}" for k, v in sample.values.items())
        raise ScenarioError(f"study sample {sample.index}: {exc} (its values: {shown})") from None
    return scenario, params


def make_samples(study: Study) -> list[tuple[Sample, Scenario]]:
    """Every sample with its scenario, built and validated now, one after the other (a tuning set
    holds its scenarios; a study builds each when it runs, :mod:`.execute`)."""
    samples = Samples(study)
    return [(s, build_scenario(samples.base, s)) for s in samples]
