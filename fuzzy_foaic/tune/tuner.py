"""Equal-budget tuning with Optuna: every strategy gets exactly ``N`` trials over its declared space.

Per strategy one Optuna study (minimize) lives in ``DIR/optuna.log``, a
``JournalStorage(JournalFileBackend(...))``: every ask and tell is appended (and fsynced) as it
happens, so an interrupted tuning resumes from the file.

* Trial 0 is the strategy's default parameters (those of the first training scenario), enqueued
  with ``study.enqueue_trial``: the best trial is never worse than the default on the training
  objective, by construction.
* Trials are asked and told in batches of a fixed size ``B`` (``--batch``, recorded): batch ``k`` is
  trials ``kB .. kB + B - 1``, all asked before any is told, evaluated in parallel on the executor
  (together with the other strategies' batches of the same round), then told in number order.
* The sampler is TPE (``optuna.samplers.TPESampler``, ``n_startup_trials`` random trials first,
  constant liar for the trials of a batch still running). It is re-created before every ask with
  the seed ``SeedSequence([seed, trial number])``, so a trial's values depend only on the seed, its
  number and the trials before it: a rerun gives the same trials, and so does a resumed run (the
  trials of the interrupted batch are evaluated again with the values stored for them, and the
  batch is completed up to its boundary before the next one is asked).
* A resumed study tops up to ``N`` trials, never more; one with more than ``N`` is an error.
"""

from __future__ import annotations

import hashlib
import json
import math
import signal
import sys
import threading
import warnings
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._threads import share, thread_environment
from ..bench.construct import distinct_strategies
from ..bench.results import OutputError, environment_metadata, write_atomic
from ..control.registry import provenance
from ..scenario import ScenarioError
from ..study.execute import StudyRunError, check_engine, run_local, run_ray
from ..study.plan import Row
from .objective import PENALTY, Objective
from .sets import Case, Target

STORAGE_NAME = "optuna.log"
RESULTS_NAME = "tuning.json"
SAMPLER = "TPESampler"


@dataclass(frozen=True)
class Settings:
    """Everything a tuning's trials depend on, apart from the strategies and the training set."""

    objective: Objective
    budget: int
    """``N``: trials per strategy."""
    seed: int = 0
    batch_size: int = 4
    """``B``: trials asked, then evaluated in parallel, then told, per round."""
    startup_trials: int = 10
    """TPE's ``n_startup_trials`` (random sampling before the Parzen estimators are used)."""

    def __post_init__(self) -> None:
        for name, value, low in (("--budget", self.budget, 1), ("--batch", self.batch_size, 1),
                                 ("--startup-trials", self.startup_trials, 1)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ScenarioError(f"{name} = {value!r} is out of range: allowed a whole number >= {low}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**32:
            raise ScenarioError(f"--seed = {self.seed!r} is out of range: allowed [0, 2^32 - 1]")

    def sampler_doc(self) -> dict:
        return {
            "name": SAMPLER,
            "n_startup_trials": self.startup_trials,
            "multivariate": True,
            "constant_liar": True,
            "seeding": "re-created before each ask with seed SeedSequence([seed, trial number])",
        }


def trial_seed(seed: int, number: int) -> int:
    """The sampler's seed for trial ``number``: ``SeedSequence([seed, number])`` in [0, 2^32)."""
    return int(np.random.SeedSequence([seed, number]).generate_state(1, dtype=np.uint32)[0])


def _sampler(settings: Settings, number: int):
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.samplers.TPESampler(
            seed=trial_seed(settings.seed, number),
            n_startup_trials=settings.startup_trials,
            multivariate=True,
            constant_liar=True,
        )


# ----------------------------------------------------------------------------- executor


class Executor:
    """Runs rows (one simulation each) on the study's executors: the local process pool
    (:func:`fuzzy_foaic.study.execute.run_local`) or Ray (:func:`~fuzzy_foaic.study.execute.run_ray`,
    one Ray instance for the whole tuning, started here or joined at ``address``)."""

    def __init__(
        self, kind: str = "local", jobs: int = 1, address: str | None = None, engine: str = "batch", backend: str = "mujoco"
    ) -> None:
        if kind not in ("local", "ray"):
            raise ScenarioError(f"--executor {kind!r} is not allowed: choose local or ray")
        if address and kind != "ray":
            raise ScenarioError("--address: only with --executor ray")
        check_engine(engine)
        self.kind, self.jobs, self.address, self.engine = kind, jobs, address, engine
        self.backend = backend
        """The batched engine's physics (``mujoco``, ``warp:cpu``, ``warp:cuda``; ``docs/warp.md``)."""
        self._started = False

    def __enter__(self) -> Executor:
        if self.kind == "ray":
            try:
                import ray
            except ImportError:
                raise StudyRunError("--executor ray: Ray is not installed (pip install 'fuzzy_foaic[ray]')") from None
            if not ray.is_initialized():
                try:
                    if self.address:
                        ray.init(address=self.address, log_to_driver=False, runtime_env=_ray_env())
                    else:
                        ray.init(num_cpus=self.jobs, include_dashboard=False, log_to_driver=False, runtime_env=_ray_env())
                except Exception as exc:  # ConnectionError, RuntimeError, ValueError from Ray
                    where = f"--address {self.address}" if self.address else "a local Ray instance"
                    raise StudyRunError(f"--executor ray: cannot start or join {where} ({exc})") from None
                self._started = True
        return self

    def __exit__(self, *exc) -> None:
        if self._started:
            import ray

            ray.shutdown()
            self._started = False

    def run(self, rows: list[Row]) -> list[dict]:
        """The records of ``rows`` (``Row.sample`` unique), in the order of ``rows``."""
        out: dict[int, dict] = {}

        def on_batch(records) -> None:
            for r in records:
                out[r["sample"]] = r

        if self.kind == "local":
            run_local(rows, self.jobs, on_batch, self.engine, backend=self.backend)
        else:
            run_ray(rows, self.jobs, None, on_batch, self.engine, backend=self.backend)
        return [out[r.sample] for r in rows]


# ----------------------------------------------------------------------------- studies


def _fingerprint_doc(target: Target, train: list[Case], settings: Settings) -> dict:
    return {
        "strategy": target.spec,
        "space": {d.key: [d.low, d.high, "log" if d.log else "linear", "int" if d.integer else "float"]
                  for d in target.dims},
        "defaults": target.defaults,
        "objective": settings.objective.text,
        "penalty": PENALTY,
        "seed": settings.seed,
        "batch_size": settings.batch_size,
        "sampler": settings.sampler_doc(),
        "train": [[c.label, hashlib.sha256(json.dumps(c.scenario.raw, sort_keys=True, default=repr).encode())
                   .hexdigest()] for c in train],
    }


def open_study(storage, target: Target, train: list[Case], settings: Settings, where: Path):
    """The strategy's study in ``storage``: created (with trial 0 enqueued) or resumed, after
    checking that it was made with the same settings and training set."""
    import optuna

    name = f"tune:{target.name}"
    doc = _fingerprint_doc(target, train, settings)
    fingerprint = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
    study = optuna.create_study(storage=storage, study_name=name, direction="minimize", load_if_exists=True)
    old = study.user_attrs.get("fingerprint")
    if old is None:
        study.set_user_attr("settings", doc)
        study.set_user_attr("fingerprint", fingerprint)
    elif old != fingerprint:
        before = study.user_attrs.get("settings", {})
        changed = [k for k in doc if before.get(k) != json.loads(json.dumps(doc[k]))] or ["settings"]
        raise OutputError(
            f"--out {where}: it holds a tuning of {target.name} with another {', '.join(changed)}; "
            "choose another --out (or delete that folder) to start a new tuning"
        )
    trials = study.get_trials(deepcopy=False)
    if not trials:
        study.enqueue_trial(dict(target.defaults), user_attrs={"default": True})
    asked = sum(1 for t in study.get_trials(deepcopy=False) if t.state != optuna.trial.TrialState.WAITING)
    if asked > settings.budget:
        raise ScenarioError(
            f"--budget {settings.budget}: {where} already holds {asked} trials of {target.name}; "
            f"give --budget >= {asked}, or another --out"
        )
    return study


@contextmanager
def _sigint_deferred():
    """Hold SIGINT (Ctrl-C) back until the block ends, so that an ask (the trial and all its values)
    or a tell is written whole: an interrupt never leaves a trial with part of its values."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _suggest(trial, dims) -> dict[str, Any]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {d.key: d.suggest(trial) for d in dims}


def _next_batch(study, target: Target, settings: Settings) -> list:
    """``(trial, values)`` of the current batch: the trials left running by an interruption
    (evaluated again with their stored values; a trial whose ask was cut short by a hard kill gets
    its missing values from the sampler seeded for it), then new asks up to the batch boundary
    (a multiple of ``B``) or the budget."""
    import optuna

    state = optuna.trial.TrialState
    frozen = study.get_trials(deepcopy=False)
    batch = []
    for ft in sorted(frozen, key=lambda t: t.number):
        if ft.state == state.RUNNING:
            study.sampler = _sampler(settings, ft.number)
            with _sigint_deferred():
                trial = optuna.trial.Trial(study, ft._trial_id)  # a handle on a stored trial
                batch.append((trial, _suggest(trial, target.dims)))
    asked = sum(1 for t in frozen if t.state != state.WAITING)
    while asked < settings.budget and (not batch or asked % settings.batch_size != 0):
        study.sampler = _sampler(settings, asked)
        with _sigint_deferred():
            trial = study.ask()
            batch.append((trial, _suggest(trial, target.dims)))
        asked += 1
    return batch


def tune(
    targets: list[Target],
    train: list[Case],
    settings: Settings,
    out_dir: Path,
    executor: Executor,
    on_round: Callable[[dict[str, int]], None] | None = None,
    meta: dict | None = None,
    on_start: Callable[[], None] | None = None,
) -> dict:
    """Run the missing trials of every strategy; keep ``DIR/tuning.json`` up to date after each
    round; return its content. ``on_start`` is called once the folder's trials are accepted, before
    the first trial runs (a warning printed there is never followed by a refusal)."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    distinct_strategies(t.spec for t in targets)  # one name, one controller
    try:
        storage = JournalStorage(JournalFileBackend(str(out_dir / STORAGE_NAME)))
    except OSError as exc:
        raise OutputError(f"--out {out_dir}: cannot keep the study file there ({exc.strerror or exc})") from None
    studies = {t.name: open_study(storage, t, train, settings, out_dir) for t in targets}
    base_meta = {**environment_metadata(), "strategies": {t.spec: provenance(t.spec) for t in targets}, **(meta or {})}
    if on_start is not None:
        on_start()
    while True:
        rows: list[Row] = []
        plan: list[tuple[Target, Any, int]] = []
        for t in targets:
            for trial, params in _next_batch(studies[t.name], t, settings):
                values = {k: params[k] for k in sorted(params)}
                plan.append((t, trial, len(rows)))
                for case in train:
                    rows.append(Row(len(rows), t.name, t.spec, t.apply(case.scenario, values)))
        if not rows:
            break
        records = executor.run(rows)
        n = len(train)
        for t, trial, start in plan:
            runs = records[start : start + n]
            value, means = settings.objective.of_runs(runs)
            with _sigint_deferred():
                trial.set_user_attr("metrics", means)
                trial.set_user_attr("runs", [{"scenario": c.label, **_clean(r)} for c, r in zip(train, runs)])
                trial.set_user_attr("failed_runs", sum(1 for r in runs if r["failed"]))
                studies[t.name].tell(trial.number, value)
        doc = results_doc(targets, studies, train, settings, base_meta)
        write_atomic(out_dir / RESULTS_NAME, json.dumps(doc, indent=2, allow_nan=False) + "\n")
        if on_round is not None:
            on_round({t.name: doc["strategies"][t.name]["trials_done"] for t in targets})
    doc = results_doc(targets, studies, train, settings, base_meta)
    write_atomic(out_dir / RESULTS_NAME, json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return doc


def _clean(record: dict) -> dict:
    out = {}
    for k, v in record.items():
        if k in ("sample", "strategy"):
            continue
        out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
    return out


def results_doc(targets: list[Target], studies: dict, train: list[Case], settings: Settings, meta: dict) -> dict:
    """``tuning.json``: the settings, and per strategy its space, defaults, every finished trial
    (number, parameters, objective, averaged metrics, every training run) and the best one."""
    import optuna

    done = optuna.trial.TrialState.COMPLETE
    out: dict = {
        "settings": {
            "objective": settings.objective.text,
            "penalty": PENALTY,
            "budget": settings.budget,
            "seed": settings.seed,
            "batch_size": settings.batch_size,
            "sampler": settings.sampler_doc(),
            "optuna": optuna.__version__,
            "train": [{"label": c.label, "source": c.scenario.source} for c in train],
        },
        "meta": meta,
        "strategies": {},
    }
    for t in targets:
        trials = [ft for ft in studies[t.name].get_trials(deepcopy=False) if ft.state == done]
        trials.sort(key=lambda ft: ft.number)
        rows = [
            {
                "number": ft.number,
                "default": bool(ft.user_attrs.get("default", False)),
                "params": {k: ft.params[k] for k in sorted(ft.params)},
                "objective": ft.value,
                "failed_runs": ft.user_attrs.get("failed_runs"),
                "metrics": ft.user_attrs.get("metrics"),
                "runs": ft.user_attrs.get("runs"),
            }
            for ft in trials
        ]
        best = min(rows, key=lambda r: (r["objective"], r["number"])) if rows else None
        out["strategies"][t.name] = {
            "spec": t.spec,
            "space": {d.key: {"low": d.low, "high": d.high, "log": d.log, "type": "int" if d.integer else "float"}
                      for d in t.dims},
            "defaults": t.defaults,
            "defaults_agree": t.defaults_agree,
            "trials_done": len(rows),
            "best": None if best is None else {k: best[k] for k in ("number", "params", "objective")},
            "trials": rows,
        }
    return out


def progress_printer(budget: int) -> Callable[[dict[str, int]], None]:
    """A one-line progress report per round on stderr (when it is a terminal)."""

    def show(done: dict[str, int]) -> None:
        if sys.stderr.isatty():
            print("  " + ", ".join(f"{k} {v}/{budget}" for k, v in done.items()), file=sys.stderr)

    return show


def _ray_env() -> dict:
    """Ray's workers: their BLAS/OpenMP threads limited before NumPy loads there (:mod:`fuzzy_foaic._threads`)."""
    return {"env_vars": thread_environment(share())}
