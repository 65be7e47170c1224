"""Samples of a study: unit samples from ``scipy.stats.qmc`` (or SALib's Saltelli design),
mapped through each key's inverse CDF, and one scenario per sample.

Every strategy runs on the SAME samples and the same per-run seed (common random
numbers: the comparison between strategies is paired, sample by sample).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import qmc

from ..bench.loop import strategy_kwargs
from ..scenario import Scenario, ScenarioError, scenario_from_dict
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
    """One sample: its index, the values of the varied keys, the run seed and the scenario."""

    index: int
    values: dict[str, Any]
    seed: int
    scenario: Scenario


def sample_values(study: Study) -> list[dict[str, Any]]:
    """The varied keys' values of every sample, in order (reproducible for a seed)."""
    p = study.params
    u = unit_samples(p.samples, len(study.vary), p.sampler, p.seed)
    return [{d.key: d.value(row[j]) for j, d in enumerate(study.vary)} for row in u]


def make_samples(study: Study) -> list[Sample]:
    """Every sample's scenario, validated (and every strategy's parameters on it) before any run."""
    base = study.scenario
    out = []
    for i, values in enumerate(sample_values(study)):
        raw = copy_tables(base.raw)
        for key, value in values.items():
            set_dotted(raw, key, value)
        seed = run_seed(study.params.seed, i)
        raw.setdefault("scenario", {})["seed"] = seed
        try:
            scenario = scenario_from_dict(raw, base.source)
            for s in study.strategies:
                strategy_kwargs(s, scenario)
        except ScenarioError as exc:
            shown = ", ".join(f"{k} = {v!r}" for k, v in values.items())
            raise ScenarioError(f"study sample {i} ({shown}): {exc}") from None
        out.append(Sample(i, values, seed, scenario))
    return out
