"""A study's plan: its rows (sample x strategy) as numbers, and the batches they run in.

:func:`make_plan` draws the unit design and the seeds (:class:`~.sampler.Samples`) and holds no
scenario: a row is ``(sample, strategy)``; :meth:`Plan.bind` gives a batch's rows their samples
(:class:`~.sampler.Draw`: the values and the seed) when it is dispatched, and :func:`built`, in
the worker, builds and validates each sample's scenario for that batch only.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from ..bench.construct import check_strategy_tables, distinct_strategies
from ..scenario import Scenario
from .columns import RESULT_COLUMNS
from .sampler import Draw, Samples, build_scenario
from .spec import Study

BATCH_CELLS = 4_000_000
"""The most ``worlds x periods`` of one lockstep batch (its metric traces: ~100 MB)."""
DEVICE_WORLDS = 16_384
"""The most worlds of one batch on a Warp device (``--backend warp``)."""
DEVICE_CELLS = 48_000_000
"""The most ``worlds x periods`` of one batch on a Warp device (its metric traces: ~1.2 GB of host memory)."""


class Row(NamedTuple):
    """One run of the study: sample ``sample`` with strategy ``strategy`` (its table name). A tuple:
    a plan of 65 536 x 6 rows makes them in well under a second, about 80 bytes each."""

    sample: int
    strategy: str
    spec: str
    """What names the strategy for :func:`fuzzy_foaic.bench.loop.run`."""
    scenario: Scenario | None = None
    """``None`` in a study's plan (:meth:`Plan.rows`): the scenario of :attr:`draw`, built where it runs."""
    draw: Draw | None = None
    """The sample a study's row runs on, given to the row when its batch is dispatched (:meth:`Plan.bind`)."""
    params: Any = None
    """The strategy's ``Params`` validated on :attr:`scenario` when its sample was built
    (:func:`built`), which the run carries; ``None``: the run validates them."""


def built(rows: list[Row]) -> list[Row]:
    """``rows`` with their scenarios: a drawn sample's built once for its rows here, and validated
    with the parameters of its rows' strategies (a batch of one strategy checks that one)."""
    scenarios: dict[int, tuple[Scenario, dict[str, Any]]] = {}
    specs: dict[int, dict[str, None]] = {}
    for r in rows:
        specs.setdefault(r.sample, {})[r.spec] = None
    out = []
    for r in rows:
        if r.scenario is None:
            if r.draw is None:
                raise ValueError(f"row {r.sample}/{r.strategy}: neither a scenario nor a drawn sample")
            if r.sample not in scenarios:
                scenarios[r.sample] = r.draw.build(tuple(specs[r.sample]))
            scenario, params = scenarios[r.sample]
            r = Row(r.sample, r.strategy, r.spec, scenario, params=params[r.spec])
        out.append(r)
    return out


@dataclass
class Plan:
    """A study's rows, as numbers: the samples (:class:`~.sampler.Samples`: the unit design and the
    seeds), the strategies and the fingerprint; no scenario (each is built where its row runs)."""

    study: Study
    samples: Samples
    strategies: tuple[str, ...]
    """Table names of the strategies, in the study's order."""
    specs: tuple[str, ...]
    fingerprint: str
    ran: int = 0
    """Rows run by the last :func:`run_study` (the others were read back with ``resume``)."""
    _columns: dict[str, list] | None = field(default=None, repr=False)

    def rows(self) -> list[Row]:
        """Every row, in plan order (sample, then strategy), without its scenario."""
        pairs = tuple(zip(self.strategies, self.specs))
        return [Row(i, name, spec) for i in range(len(self.samples)) for name, spec in pairs]

    def order(self) -> dict[tuple[int, str], int]:
        return {(r.sample, r.strategy): i for i, r in enumerate(self.rows())}

    def holds(self, sample: Any, strategy: Any) -> bool:
        """Whether ``(sample, strategy)`` is one of the plan's rows."""
        return isinstance(sample, int) and 0 <= sample < len(self.samples) and strategy in self.strategies

    def bind(self, rows: list[Row]) -> list[Row]:
        """``rows`` with their samples drawn (:class:`~.sampler.Draw`), for a batch being dispatched."""
        draws: dict[int, Draw] = {}
        out = []
        for r in rows:
            if r.scenario is None and r.draw is None:
                if r.sample not in draws:
                    draws[r.sample] = self.samples.draw(r.sample)
                r = Row(r.sample, r.strategy, r.spec, draw=draws[r.sample])
            out.append(r)
        return out

    def longest(self, rows: list[Row]) -> int:
        """The most control periods of the rows' scenarios (what sizes a lockstep batch)."""
        return self.samples.longest((r.sample for r in rows), self.study.scenario.timing)

    def columns(self) -> dict[str, list]:
        """Each varied key's values over the samples (for the table; computed once, when first asked)."""
        if self._columns is None:
            self._columns = {k: self.samples.column(k) for k in self.study.keys}
        return self._columns


def make_plan(study: Study) -> Plan:
    """Samples, rows and the study's fingerprint (what a resumed table must match).

    Cheap (numbers, no scenario per sample): the unit design (the seeds when asked). Checked now, before
    any run: the strategies, each varied key's smallest and largest drawn value on the base
    scenario (:meth:`~.sampler.Samples.check_ranges`), and sample 0's scenario built with every
    strategy's parameters and tables. Each sample's whole scenario (the keys together, every
    strategy's parameters on it) is checked when its batch runs (:func:`built`)."""
    samples = Samples(study)
    specs = tuple(study.strategies)
    names = tuple(distinct_strategies(specs))  # one name, one controller: a plug-in under a built-in's name refused
    samples.check_ranges(study.scenario)  # each key's drawn extremes, alone on the base scenario
    # every sample has the same tables (the varied keys only change values): one check
    first = build_scenario(samples.base, samples[0]) if len(samples) else study.scenario
    check_strategy_tables(first, specs)
    doc = {
        "scenario": study.scenario.raw,
        "study": {
            "samples": study.params.samples,
            "seed": study.params.seed,
            "sampler": study.params.sampler,
            "vary": [[d.key, d.kind, list(d.args), list(d.bounds or ())] for d in study.vary],
        },
        "strategies": list(specs),
        "columns": list(RESULT_COLUMNS),  # a table written by a version with other metrics is not resumed
    }
    fingerprint = hashlib.sha256(json.dumps(doc, sort_keys=True, default=repr).encode()).hexdigest()
    return Plan(study, samples, names, specs, fingerprint)


def by_strategy(rows: list[Row]) -> list[Row]:
    """``rows`` with each strategy's together, in the order the strategies first appear (and the
    samples' order within each): a lockstep batch then steps one strategy over many worlds, whose
    law is one batched object over lanes (a batch's results do not depend on who shares it)."""
    order: dict[str, int] = {}
    for r in rows:
        order.setdefault(r.strategy, len(order))
    return sorted(rows, key=lambda r: order[r.strategy])


def batches(
    rows: list[Row],
    workers: int,
    max_size: int = 16,
    engine: str = "run",
    longest: int | None = None,
    backend: str = "mujoco",
) -> list[list[Row]]:
    """Consecutive rows in batches: about four batches per worker, at most ``max_size`` rows each
    (the lockstep engine: each strategy's rows together, :func:`by_strategy`; up to 256, and at most :data:`BATCH_CELLS` worlds x periods, ``longest``
    the most control periods of a row, else read from the rows' scenarios; on a Warp device,
    ``backend`` not ``mujoco``, one batch per worker of up to :data:`DEVICE_WORLDS` worlds and
    :data:`DEVICE_CELLS` cells)."""
    if not rows:
        return []
    share = 4
    if engine == "batch":
        rows = by_strategy(rows)
        if longest is None:
            longest = max(r.scenario.timing.steps for r in rows)
        max_size = max(1, min(256, BATCH_CELLS // (longest + 1)))
        if backend != "mujoco":  # a device wants its worlds in as few calls as possible
            max_size, share = max(1, min(DEVICE_WORLDS, DEVICE_CELLS // (longest + 1))), 1
    size = max(1, min(max_size, math.ceil(len(rows) / (share * max(1, workers)))))
    return [rows[i : i + size] for i in range(0, len(rows), size)]
