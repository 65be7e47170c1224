"""The warm-up ``make venv`` runs (``bench.warmup``) compiles what the engines' runs need: after it,
other scenarios, batch sizes and world counts that end at other times compile nothing more."""

from pathlib import Path

from numba.core.registry import CPUDispatcher

import fuzzy_foaic.bench.period_rows
import fuzzy_foaic.bench.stops
import fuzzy_foaic.plants.friction
import fuzzy_foaic.plants.ik_step
import fuzzy_foaic.plants.inner_loop
import fuzzy_foaic.plants.row_kernels
import fuzzy_foaic.plants.wrist
from fuzzy_foaic.bench import warmup
from fuzzy_foaic.bench.batch import run_lockstep
from fuzzy_foaic.bench.loop import run
from fuzzy_foaic.bench.records import RunSpec
from fuzzy_foaic.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
MODULES = (
    fuzzy_foaic.bench.period_rows, fuzzy_foaic.bench.stops, fuzzy_foaic.plants.friction, fuzzy_foaic.plants.ik_step,
    fuzzy_foaic.plants.inner_loop, fuzzy_foaic.plants.row_kernels, fuzzy_foaic.plants.wrist,
)  # fmt: skip


def _signatures() -> dict[str, int]:
    """The types each compiled loop (called from Python) is compiled for, by name."""
    return {
        f"{m.__name__}.{name}": len(obj.signatures)
        for m in MODULES
        for name, obj in vars(m).items()
        if isinstance(obj, CPUDispatcher)
    }


def _spec(name: str, duration: float, strategy: str = "fo-aic") -> RunSpec:
    overrides = {"timing.duration_s": duration, "timing.contact_stage_s": 0.3, "sensor.noise_std_n": 0.1}
    return RunSpec(f"{name}-{duration}", strategy, load_scenario(SCENARIOS / f"{name}.toml", overrides))


def test_after_the_warm_up_other_runs_and_batches_compile_nothing_more():
    warmup.warm()
    before = _signatures()
    run(_spec("onedof-constant", 0.5))
    run(_spec("puma560-sine", 0.5))
    run_lockstep([_spec("puma560-sine", d) for d in (0.5, 0.7, 0.6)] + [_spec("onedof-constant", 0.5)], traces=False)
    run_lockstep([_spec("puma560-cylinder-sine", d) for d in (0.5, 0.4, 0.6)])
    assert _signatures() == before
