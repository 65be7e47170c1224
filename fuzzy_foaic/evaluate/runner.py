"""Running a protocol for some strategies: each tuned with the tuner's own functions, then run on
the protocol's held-out study with the study's own functions; one result file per strategy.

``DIR/strategies/<name>/`` keeps the strategy's tuning (``optuna.log``, ``tuning.json``), its
tuned values as a parameters file (``tuned.toml``: the ``[strategy.<name>]`` tables, for
``run``/``bench``/``study --params``) and its study (``study.parquet``; one folder per part of a test set
of several studies);
``DIR/strategies/<name>.json`` its result: the protocol identity, where the controller comes from
(``strategy_source``, as ``bench`` records it), the tuned parameters, the study's statistics of it
(:func:`fuzzy_foaic.study.summary.summarize`) and its record on every test sample (per part and
pooled for a test set of several studies). ``DIR/protocol.json`` holds the identity of the
protocol the folder was made with: a folder never mixes two protocols.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

from ..bench.results import OutputError, write_atomic
from ..control.registry import builtin_names, provenance, resolve
from ..scenario import ScenarioError
from .protocol import Protocol, short
from .scorecard import pooled

RESULT_FORMAT = "fuzzy_foaic.evaluate.result/1"
IDENTITY_NAME = "protocol.json"
TUNED_NAME = "tuned.toml"
"""The tuned values of a strategy, ``DIR/strategies/<name>/tuned.toml`` (``--params FILE``)."""


def result_path(folder: Path, name: str) -> Path:
    return folder / "strategies" / f"{name}.json"


def claim_folder(out_dir: Path, ident: dict, write: bool = True) -> None:
    """Record the protocol of ``out_dir`` (``protocol.json``; only check with ``write`` false), or
    refuse a folder made with another."""
    path = out_dir / IDENTITY_NAME
    if path.is_file():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = {}
        if old.get("hash") != ident["hash"]:
            raise OutputError(
                f"--out {out_dir}: it holds results of protocol {short(old) if 'hash' in old else '(unreadable)'}, "
                f"not {short(ident)} (another protocol file or code); choose another --out"
            )
        return
    if write:
        write_atomic(path, json.dumps(ident, indent=2, sort_keys=True) + "\n")


def read_result(folder: Path, name: str, ident: dict, option: str, protocol_arg: str | None = None) -> dict | None:
    """The result of ``name`` in ``folder``, or ``None`` when there is none; an error when it was
    made with another protocol (the hash guards against mixing protocols), suggesting the command
    that makes it again with ``protocol_arg`` (what ``--protocol`` was given: a shipped name or a path)."""
    path = result_path(folder, name)
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise OutputError(f"{option} {folder}: {path} is not a readable result ({exc})") from None
    if doc.get("protocol", {}).get("hash") != ident["hash"]:
        raise ScenarioError(
            f"{option} {folder}: {path.name} was made with protocol {short(doc['protocol'])}, not {short(ident)}; "
            f"rerun fuzzy-foaic evaluate --builtins --protocol {protocol_arg or ident['name']} --out {folder}"
        )
    return doc


def run_protocol(protocol: Protocol, ident: dict, specs: list[str], out_dir: Path, executor,
                 resume: bool = False, on_stage=None, progress: bool = False) -> dict[str, dict]:
    """Tune and test every strategy of ``specs`` (one after the other, on ``executor``: a
    :class:`fuzzy_foaic.tune.tuner.Executor` already entered); return ``{name: result}``. With
    ``resume``, a strategy whose result is there (same protocol) is kept, and an interrupted
    tuning or study continues; without, each strategy starts afresh. ``on_stage(name, stage,
    detail)`` is called as each stage starts (``tuning``, ``test``) and ends (``done``, ``kept``);
    ``progress`` shows the tuner's and the study's bars (on a terminal)."""
    train, targets = check_strategies(protocol, specs)
    out: dict[str, dict] = {}
    for spec in specs:
        name = resolve(spec).name
        if resume:
            kept = read_result(out_dir, name, ident, "--out")
            if kept is not None and kept.get("spec") == spec:
                out[name] = kept
                _stage(on_stage, name, "kept", f"the result in {result_path(out_dir, name)}")
                continue
        out[name] = _one(protocol, ident, targets[spec], train, out_dir, executor, resume, on_stage, progress)
        write_atomic(result_path(out_dir, name), json.dumps(out[name], indent=2, allow_nan=False) + "\n")
        t = out[name]["timing_s"]
        _stage(on_stage, name, "done", f"tuning {t['tuning']:.0f} s, test {t['study']:.0f} s")
    return out


def check_strategies(protocol: Protocol, specs: list[str]) -> tuple[list, dict]:
    """The training set and every strategy's tuning target, each strategy checked against the
    protocol's training and test scenarios before anything runs; ``(train, {spec: target})``."""
    from ..study.spec import load_study
    from ..tune.sets import load_set

    train = load_set([str(p) for p in protocol.train], "tuning.train", specs)
    targets = {spec: _target(spec, train) for spec in specs}
    for _, path in protocol.tests:
        load_study(path, strategies=specs)
    return train, targets


def _target(spec: str, train):
    """The tuning target of ``spec``; its errors worded for ``evaluate``'s argument ``STRATEGY``."""
    from ..control.registry import StrategyError
    from ..tune.sets import make_target

    try:
        return make_target(spec, train)
    except StrategyError as exc:
        text = str(exc)
        name = resolve(spec).name
        text = text.replace(f"strategy {name!r}", f"STRATEGY {spec}", 1)
        if "search range" in text:
            text += "; evaluate tunes every strategy within the search ranges its Params declares (docs/protocol.md)"
        exc.args = (text,)
        raise


def _stage(on_stage, name: str, stage: str, detail: str) -> None:
    if on_stage is not None:
        on_stage(name, stage, detail)


def _write_tuned(folder: Path, target, best: dict, objective: str, trials: int) -> None:
    from ..tune.fragment import fragment_text

    path = folder / TUNED_NAME
    header = [f"Tuned parameters of {target.name} (fuzzy-foaic evaluate): trial {best['number']}, the best of "
              f"{trials} ({objective} = {best['objective']:.6g} on the protocol's training set).",
              f"Apply with: fuzzy-foaic bench SCENARIO --params {path}"]
    write_atomic(path, fragment_text(target.name, best["params"], header))


def _one(protocol: Protocol, ident: dict, target, train, out_dir: Path, executor, resume: bool, on_stage=None,
         progress: bool = False) -> dict:
    from ..tune.objective import parse_objective
    from ..tune.tuner import STORAGE_NAME, Settings, progress_printer, tune

    folder = out_dir / "strategies" / target.name
    tdir, sdir = folder / "tuning", folder / "study"
    if not resume and folder.exists():
        shutil.rmtree(folder)
    tdir.mkdir(parents=True, exist_ok=True)
    sdir.mkdir(parents=True, exist_ok=True)
    settings = Settings(parse_objective(protocol.objective), protocol.budget, protocol.seed, protocol.batch,
                        protocol.startup_trials)
    t0 = time.perf_counter()
    _stage(on_stage, target.name, "tuning", f"{protocol.budget} trials on {len(train)} training "
           f"scenario{'s' if len(train) != 1 else ''}")
    doc = tune([target], train, settings, tdir, executor, progress_printer(protocol.budget) if progress else None)
    t1 = time.perf_counter()
    s = doc["strategies"][target.name]
    best = s["best"]
    _write_tuned(folder, target, best, protocol.objective, s["trials_done"])
    default = next(tr["objective"] for tr in s["trials"] if tr["number"] == 0)
    overrides = {target.override_key(k): v for k, v in best["params"].items()}
    tests = {}
    for part, path in protocol.tests:
        where = sdir / part if part else sdir
        where.mkdir(parents=True, exist_ok=True)
        tests[part] = _test(protocol, part, path, target, overrides, where, executor, resume, on_stage, progress)
        tests[part]["table"] = where.relative_to(out_dir).as_posix() + "/study.parquet"
    t2 = time.perf_counter()
    out = {
        "format": RESULT_FORMAT,
        "protocol": ident,
        "strategy": target.name,
        "spec": target.spec,
        "builtin": target.spec in builtin_names(),
        "strategy_source": provenance(target.spec),
        "tuning": {
            "space": s["space"],
            "defaults": s["defaults"],
            "best": best,
            "default_objective": default,
            "trials": s["trials_done"],
            "storage": f"strategies/{target.name}/tuning/{STORAGE_NAME}",
        },
        "test": tests[""] if not protocol.parts else pooled(tests, protocol.metrics),
        "timing_s": {"tuning": round(t1 - t0, 3), "study": round(t2 - t1, 3)},
    }
    if protocol.parts:
        out["parts"] = tests
    return out


def _test(protocol: Protocol, part: str, path: Path, target, overrides: dict, sdir: Path, executor, resume: bool,
          on_stage, progress: bool) -> dict:
    """The strategy's held-out study ``path`` (a part of the test set, ``part``; ``""`` for the
    one study) with its tuned values, in ``sdir``: its statistics and its record on every sample."""
    from ..study.execute import run_study
    from ..study.spec import load_study
    from ..study.summary import summarize

    study = load_study(path, strategies=[target.spec], overrides=overrides)
    _stage(on_stage, target.name, "test", f"{study.params.samples} held-out samples{f' ({part})' if part else ''}")
    plan, table = run_study(study, sdir, executor=executor.kind, jobs=executor.jobs, address=executor.address,
                            resume=resume, engine=executor.engine, backend=executor.backend, progress=progress)
    if protocol.guard_trip_fails:
        table = _guard_trips_fail(table)
    summary = summarize(plan, table)
    keys = ("sample", *protocol.metrics, "stable", "failed", "stop_reason")
    return {
        "study": summary["study"],
        "samples": summary["samples"],
        "independent_samples": summary["independent_samples"],
        "sampler": summary["sampler"],
        "seed": summary["seed"],
        "varied": summary["varied"],
        "failures": summary["failures"][target.name],
        "metrics": {m: summary["metrics"][m][target.name] for m in protocol.metrics},
        "records": [{k: r[k] for k in keys} for r in table.to_pylist()],
    }


def _guard_trips_fail(table):
    """``table`` with every run whose force guard tripped marked failed (``score.guard_trip_fails``)."""
    import pyarrow as pa

    trips = table.column("guard_trips").to_pylist()
    failed = [bool(f) or bool(t) for f, t in zip(table.column("failed").to_pylist(), trips)]
    return table.set_column(table.schema.get_field_index("failed"), "failed", pa.array(failed, type=pa.bool_()))
