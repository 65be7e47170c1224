"""The batched strategies: the six built-ins stacked over worlds give each world's single run.

``AdmittanceStrategy.stack`` runs the same step code on arrays (one lane per world); every
operation but the Grunwald-Letnikov dot product is the same IEEE arithmetic lane by lane, so
the lanes must equal the single runs bit for bit (GL: to a few ulp, BLAS's summation order).
The fuzzy kernels' float twins (``lanes.kernel``) are checked against their lane form too.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fuzzy_foaic.control import lanes
from fuzzy_foaic.control.fuzzy import FastFuzzyRule
from fuzzy_foaic.control.strategies import (
    BUILTINS,
    AdaptiveParams,
    AdmittanceStrategy,
    FractionalParams,
    FuzzyParams,
    ImpedanceParams,
    PIDParams,
    StrategyConfig,
)


def _config(seed: int, operator: str, inference: str) -> StrategyConfig:
    r = np.random.default_rng(seed)
    return StrategyConfig(
        impedance=ImpedanceParams(
            mass=float(r.uniform(0.5, 2.0)), damping=float(r.uniform(30.0, 60.0)), stiffness=float(r.uniform(100, 900))
        ),
        fractional=FractionalParams(
            alpha=float(r.uniform(1.1, 1.9)),
            operator=operator,
            gl_memory=40,
            ioa_form=str(r.choice(["paper", "parallel", "effective"])),
        ),
        fuzzy=FuzzyParams(
            inference=inference,
            error_range_n=float(r.uniform(2.0, 15.0)),
            universe_subdivisions=int(r.integers(1, 20)),
            output_map=str(r.choice(["paper", "affine"])),
        ),
        pre_pid=PIDParams(kp=float(r.uniform(0.5, 2.0)), kd=float(r.choice([0.0, 1e-3]))),
        adaptive=AdaptiveParams(sigma_fraction=float(r.uniform(0.1, 1.0))),
    )


def _build(law, config: StrategyConfig) -> AdmittanceStrategy:
    return law(0.004, **{f.name: getattr(config, f.name) for f in dataclasses.fields(config)})


def _plant(u, k: int, lane):
    """A stiff wall 1 mm in, with a ripple: the force each world feeds back (floats or lanes)."""
    return np.maximum(0.0, 4000.0 * (u - 0.001)) + 0.3 * np.sin(0.37 * k + lane)


@pytest.mark.parametrize("operator", ["ioa", "gl", "oustaloup"])
@pytest.mark.parametrize("inference", ["mamdani", "weighted-centre"])
@pytest.mark.parametrize("law", BUILTINS, ids=lambda b: b.name)
def test_stacked_lanes_equal_single_runs(law, operator, inference):
    worlds = [_build(law, _config(i, operator, inference)) for i in range(10)]
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(worlds):
        groups.setdefault(s.structure(), []).append(i)
    for idx in groups.values():
        batch = AdmittanceStrategy.stack([worlds[i] for i in idx])
        singles = [_build(law, _config(i, operator, inference)) for i in idx]
        batch.reset()
        lane = np.arange(len(idx), dtype=float)
        f_d = 10.0 + lane
        f_e = np.zeros(len(idx))
        f_e1 = [0.0] * len(idx)
        gl = law.fractional and operator == "gl"
        for k in range(250):
            u = batch.step(f_e, f_d)
            u1 = np.array([s.step(f_e1[j], float(f_d[j])) for j, s in enumerate(singles)])
            sig = batch.signals()
            sig1 = [s.signals() for s in singles]
            if gl:  # BLAS's dot product against the row-wise one: a few ulp, not amplified
                np.testing.assert_allclose(u, u1, rtol=1e-12, atol=1e-18)
            else:
                assert np.array_equal(u, u1), (k, u, u1)
                assert np.array_equal(sig["sigma"], [s["sigma"] for s in sig1])
                assert np.array_equal(sig["rho"], [s["rho"] for s in sig1])
            f_e = _plant(u, k, lane)
            f_e1 = [float(_plant(x, k, j)) for j, x in enumerate(u1)]


def test_structures_that_differ_are_refused():
    law = {b.name: b for b in BUILTINS}["fo-aic"]
    a = _build(law, StrategyConfig(fractional=FractionalParams(operator="gl", gl_memory=10)))
    b = _build(law, StrategyConfig(fractional=FractionalParams(operator="gl", gl_memory=20)))
    with pytest.raises(ValueError, match="structures"):
        AdmittanceStrategy.stack([a, b])


@pytest.mark.parametrize("inference", ["mamdani", "weighted-centre"])
def test_fuzzy_float_twin_equals_lanes_and_scikit_grid(inference):
    """The float twin (inlined helpers) and the lane form of the fuzzy kernel give the same
    numbers over the whole input plane, saturated corners and cell edges included."""
    rng = np.random.default_rng(3)
    grid = np.linspace(-12.0, 12.0, 49)  # every cell edge (-10, -6.67, ...) and beyond the universe
    e = np.concatenate([np.repeat(grid, grid.size), rng.uniform(-11, 11, 4000)])
    de = np.concatenate([np.tile(grid, grid.size), rng.uniform(-11, 11, 4000)])
    for n in (1, 3, 10):
        one = FastFuzzyRule(inference, n)
        many = FastFuzzyRule.stack([FastFuzzyRule(inference, n)] * e.size)
        lanes_out = many(e, de)
        floats = np.array([one(float(a), float(b)) for a, b in zip(e, de)])
        assert np.array_equal(lanes_out, floats)


def test_kernel_inlines_helpers():
    """``lanes.kernel`` compiles a float twin with the helpers as conditionals: no helper call left."""

    @lanes.kernel
    def pick(a, b, ops=lanes.FLOAT_OPS):
        return ops.select(a > b, ops.less(a, 2.0 * b), ops.negate(ops.anywhere(b)))

    names = pick.floats.__code__.co_names
    assert "select" not in names and "less" not in names and "anywhere" not in names
    for a, b in ((1.0, 0.5), (0.2, 0.0), (3.0, 1.0), (0.0, 1.0)):
        assert pick.floats(a, b) == pick(a, b)
    x = np.array([1.0, 0.2, 3.0, 0.0])
    y = np.array([0.5, 0.0, 1.0, 1.0])
    out = pick(x, y, lanes.LANE_OPS)
    assert np.array_equal(out, [pick.floats(float(a), float(b)) for a, b in zip(x, y)])
