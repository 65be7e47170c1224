"""The batched strategies: the six built-ins constructed from many worlds' parameters give each world's single run.

``BuiltinLaw.batch`` constructs the law from arrays of parameters (one lane per world) and runs
the same step code on arrays; every operation but the Grunwald-Letnikov dot product is the same
IEEE arithmetic lane by lane, so the lanes must equal the single runs bit for bit (GL: to a few
ulp, BLAS's summation order). The fuzzy kernels' one-world form is checked against their lane
form too.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fuzzy_foaic.control.builtin_laws import (
    BUILTINS,
    AdaptiveParams,
    AdmittanceStrategy,
    FractionalParams,
    FuzzyParams,
    ImpedanceParams,
    PIDParams,
    StrategyConfig,
)
from fuzzy_foaic.control.fuzzy import FastFuzzyRule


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


def _groups(config: StrategyConfig) -> dict:
    return {f.name: getattr(config, f.name) for f in dataclasses.fields(config)}


def _build(law, config: StrategyConfig) -> AdmittanceStrategy:
    return law(0.004, **_groups(config))


def _plant(u, k: int, lane):
    """A stiff wall 1 mm in, with a ripple: the force each world feeds back (floats or lanes)."""
    return np.maximum(0.0, 4000.0 * (u - 0.001)) + 0.3 * np.sin(0.37 * k + lane)


@pytest.mark.parametrize("operator", ["ioa", "gl", "oustaloup"])
@pytest.mark.parametrize("inference", ["mamdani", "weighted-centre"])
@pytest.mark.parametrize("law", BUILTINS, ids=lambda b: b.name)
def test_batched_lanes_equal_single_runs(law, operator, inference):
    worlds = [_build(law, _config(i, operator, inference)) for i in range(10)]
    groups: dict[tuple, list[int]] = {}
    for i, s in enumerate(worlds):
        groups.setdefault(s.structure(), []).append(i)
    for idx in groups.values():
        batch = law.batch(0.004, [_groups(_config(i, operator, inference)) for i in idx])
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
    a = StrategyConfig(fractional=FractionalParams(operator="gl", gl_memory=10))
    b = StrategyConfig(fractional=FractionalParams(operator="gl", gl_memory=20))
    with pytest.raises(ValueError, match=r"^fractional\.gl_memory: 10 and 20 cannot share a batch"):
        law.batch(0.004, [_groups(a), _groups(b)])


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
        many = FastFuzzyRule(inference, np.full(e.size, n))
        lanes_out = many(e, de)
        floats = np.array([one(float(a), float(b)) for a, b in zip(e, de)])
        assert np.array_equal(lanes_out, floats)


STRUCTURE = frozenset({
    "fractional.operator", "fractional.ioa_form", "fractional.gl_memory", "fractional.oustaloup_order",
    "fuzzy.inference",
})  # fmt: skip
"""What is not a number: one value for every world of a batch (docs/batch.md)."""
OTHER = {
    "impedance.mass": 2.5, "impedance.damping": 61.0, "impedance.stiffness": 900.0,
    "fractional.alpha": 1.35, "fractional.oustaloup_w_b": 0.05, "fractional.oustaloup_w_h": 60.0,
    "adaptive.sigma_fraction": 0.9,
    "fuzzy.error_range_n": 4.0, "fuzzy.rate_range_n_per_s": 150.0, "fuzzy.output_map": "affine",
    "fuzzy.universe_subdivisions": 3,
    "pre_pid.kp": 1.6, "pre_pid.ki": 3.0, "pre_pid.kd": 2e-3,
}  # fmt: skip
"""A second value, inside its allowed range, of every other field of ``StrategyConfig``."""


def _with(config: StrategyConfig, changes: dict) -> StrategyConfig:
    groups = _groups(config)
    for key, value in changes.items():
        group, name = key.split(".")
        groups[group] = dataclasses.replace(groups[group], **{name: value})
    return StrategyConfig(**groups)


def _trace(strategy, steps: int, lanes: int | None = None):
    """``u``, ``sigma``, ``rho`` of ``steps`` periods against a stiff wall 1 mm in (floats or lanes)."""
    strategy.reset()
    u = np.zeros(lanes) if lanes is not None else 0.0
    rows = []
    for k in range(steps):
        f_e = _plant(u, k, 0.0)
        u = strategy.step(f_e if lanes is not None else float(f_e), 10.0 + 0.5 * np.sin(0.1 * k))
        sig = strategy.signals()
        rows.append(np.stack(np.broadcast_arrays(u, sig["sigma"], sig["rho"])))
    return np.array(rows)  # (steps, 3) or (steps, 3, lanes)


def _combinations():
    for law in BUILTINS:
        forms = [("ioa", "parallel"), ("ioa", "effective"), ("gl", "paper"), ("oustaloup", "paper")]
        for operator, form in forms if law.fractional else [("ioa", "paper")]:
            for inference in ("mamdani", "weighted-centre") if law.sigma == "fuzzy" else ("mamdani",):
                yield law, operator, form, inference


def test_every_number_of_a_batch_is_its_own_worlds():
    """Each lane of a batch takes its own world's value of every numeric parameter, none world 0's:
    lane 0 the base parameters, lane ``j`` the base with field ``j`` changed (the last lane all of
    them at once), each lane against its own single run; and each field changes some law's run,
    so a lane given world 0's value of it would differ there."""
    from fuzzy_foaic.control.params import flatten

    assert set(flatten(StrategyConfig())) == STRUCTURE | set(OTHER)  # a new field needs a value here
    keys = list(OTHER)
    mattered: set[str] = set()
    for law, operator, form, inference in _combinations():
        base = StrategyConfig(
            fractional=FractionalParams(operator=operator, ioa_form=form, gl_memory=30, oustaloup_order=3),
            fuzzy=FuzzyParams(inference=inference),
        )
        configs = [base] + [_with(base, {key: OTHER[key]}) for key in keys] + [_with(base, OTHER)]
        lanes = _trace(law.batch(0.004, [_groups(c) for c in configs]), 120, len(configs))
        singles = [_trace(_build(law, c), 120) for c in configs]
        for j, single in enumerate(singles):
            if operator == "gl":  # BLAS's dot product against the row-wise one: a few ulp, kept well
                # below the 1e-9 by which a field's change moves a run (the check on ``mattered``)
                np.testing.assert_allclose(lanes[:, :, j], single, rtol=1e-10, atol=1e-14 * np.abs(single).max())
            else:
                assert np.array_equal(lanes[:, :, j], single), (law.name, operator, form, inference, j)
        for key, single in zip(keys, singles[1:]):
            if not np.allclose(single, singles[0], rtol=1e-9, atol=0.0):
                mattered.add(key)
    assert mattered == set(OTHER), f"fields that changed no run: {set(OTHER) - mattered}"


def test_parameters_of_many_worlds_are_checked_value_by_value():
    from fuzzy_foaic.control.params import columns

    many = columns([ImpedanceParams(mass=1.0), ImpedanceParams(mass=2.0, damping=50.0)])
    assert np.array_equal(many.mass, [1.0, 2.0]) and np.array_equal(many.damping, [44.0, 50.0])
    assert many.mass.dtype == np.float64
    with pytest.raises(ValueError, match=r"^mass = -1\.0 is out of range: allowed \(0, 1e\+06\)$"):
        ImpedanceParams(mass=np.array([1.0, -1.0]))
    with pytest.raises(ValueError, match=r"^output_map = 'linear' is not allowed"):
        FuzzyParams(output_map=np.array(["paper", "linear"]))


@pytest.mark.parametrize("operator", ["gl", "oustaloup"])
def test_an_operator_built_from_arrays_steps_each_world_as_its_own(operator):
    """The fractional operators' constructors take an array of orders (and band edges): each lane
    is the operator of its own world, its response, feedthrough and outputs (GL: to BLAS's few ulp)."""
    from fuzzy_foaic.control.fractional import GrunwaldLetnikov, Oustaloup, gl_coefficients

    alpha = np.array([1.05, 1.3, 1.7, 1.95])
    w_h = np.array([50.0, 100.0, 150.0, 300.0])
    if operator == "gl":
        many, ones = GrunwaldLetnikov(alpha, 0.004, 40), [GrunwaldLetnikov(a, 0.004, 40) for a in alpha]
    else:
        many = Oustaloup(alpha, 0.004, 4, 0.02, w_h)
        ones = [Oustaloup(a, 0.004, 4, 0.02, h) for a, h in zip(alpha, w_h)]
        w = np.logspace(-1, 2, 7)
        assert np.array_equal(many.frequency_response(w), [o.frequency_response(w) for o in ones])
    assert np.array_equal(many.feedthrough, [o.feedthrough for o in ones])
    x = np.sin(0.05 * np.arange(200))
    # GL: two summation orders of a 41-term dot product differ by at most 41 eps sum |C_i x_i|
    bound = 0.0
    if operator == "gl":
        bound = 41 * np.finfo(float).eps * np.abs(gl_coefficients(alpha, 41)).sum(axis=1) * 0.004**-alpha * (1.0 + alpha)
    for k in range(200):
        got = many.step(x[k] * (1.0 + alpha))
        want = [o.step(float(x[k] * (1.0 + a))) for o, a in zip(ones, alpha)]
        assert np.all(np.abs(got - want) <= bound), (k, got, want)


def test_worlds_of_another_oustaloup_structure_are_refused():
    from fuzzy_foaic.control.fractional import Oustaloup

    with pytest.raises(ValueError, match="cannot share a batch"):
        Oustaloup(np.array([0.5, 1.5]), 0.004)  # one more backward difference: one more section
    with pytest.raises(ValueError, match=r"^order: 3 and 4 cannot share a batch"):
        Oustaloup(np.array([1.5, 1.5]), 0.004, np.array([3, 4]))
