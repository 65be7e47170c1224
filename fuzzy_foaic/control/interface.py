"""The outer-loop strategy interface: every force controller, built-in or plug-in, is one of these.

Sign convention (stated once, used everywhere): ``f_e`` is the measured normal
contact force [N] (positive when pressing), ``f_d`` the desired one; the
force error is ``c = f_d - f_e``; the strategy returns the offset ``u`` [m] of
the commanded tool tip along the surface normal, positive INTO the surface,
added to the reference ``x_r`` (the estimated surface): ``x_c = x_r + u``.

A strategy is built by a *factory* (a class, or any callable)::

    strategy = Factory(period_s, **params)   # period_s: the control period T [s]
    strategy.reset()                         # back to rest; called before each run
    u = strategy.step(f_e, f_d)              # once per period; returns u [m] (a float)

and may offer:

* ``signals() -> Mapping[str, float]``: named internal signals of the last step
  (the built-ins give ``sigma`` and ``rho``), recorded in the traces and recordings;
* ``Factory.Params``: a frozen dataclass (see :mod:`fuzzy_foaic.control.params`)
  declaring the parameters, their units, ranges and tuning search ranges; the
  scenario's ``[strategy.<name>]`` table is validated into it and its fields are
  passed to the factory as keyword arguments;
* ``Factory.name`` (the table name, else the attribute name) and ``Factory.title``;
* ``strategy.params``: the parameters actually used (with anything resolved at
  construction), written to the run records; else the validated ``Params``;
* ``Factory.batch(period_s, parameters) -> batch``: its batched form for the batched
  engine (``docs/batch.md``), ``parameters`` one keyword dict per world; ``batch.reset()``,
  ``batch.step(f_e, f_d) -> u`` and ``batch.signals()`` on arrays of one lane per world.

A strategy holds no simulator handle: it sees only the two forces.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Strategy(Protocol):
    """What the simulation loop calls, once per control period."""

    def reset(self) -> None:
        """Return to rest: zero offset, empty histories (the run starts at rest)."""

    def step(self, f_e: float, f_d: float) -> float:
        """Take the measured and desired normal force [N]; return the offset ``u`` [m] into the surface."""


StrategyFactory = Callable[..., Strategy]
"""``Factory(period_s: float, **params) -> Strategy``."""


def signals_of(strategy: Any) -> Mapping[str, float]:
    """The strategy's ``signals()`` (an empty mapping when it has none)."""
    fn = getattr(strategy, "signals", None)
    return fn() if fn is not None else {}
