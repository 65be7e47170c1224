"""Running a protocol for some strategies: each tuned with the tuner's own functions, then run on
the protocol's held-out study with the study's own functions; one result file per strategy.

``DIR/strategies/<name>/`` keeps the strategy's tuning (``optuna.log``, ``tuning.json``) and its
study (``study.parquet``); ``DIR/strategies/<name>.json`` its result: the protocol identity, the
tuned parameters, the study's statistics of it (:func:`fuzzy_foaic.study.summary.summarize`) and
its record on every test sample. ``DIR/protocol.json`` holds the identity of the protocol the
folder was made with: a folder never mixes two protocols.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

from ..bench.results import OutputError, write_atomic
from ..control.registry import builtin_names, resolve
from ..scenario import ScenarioError
from .protocol import Protocol, short

RESULT_FORMAT = "fuzzy_foaic.evaluate.result/1"
IDENTITY_NAME = "protocol.json"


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


def read_result(folder: Path, name: str, ident: dict, option: str) -> dict | None:
    """The result of ``name`` in ``folder``, or ``None`` when there is none; an error when it was
    made with another protocol (the hash guards against mixing protocols)."""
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
            f"rerun fuzzy-foaic evaluate --builtins --protocol {ident['name']} --out {folder}"
        )
    return doc


def run_protocol(protocol: Protocol, ident: dict, specs: list[str], out_dir: Path, executor,
                 resume: bool = False, on_done=None) -> dict[str, dict]:
    """Tune and test every strategy of ``specs`` (one after the other, on ``executor``: a
    :class:`fuzzy_foaic.tune.tuner.Executor` already entered); return ``{name: result}``. With
    ``resume``, a strategy whose result is there (same protocol) is kept, and an interrupted
    tuning or study continues; without, each strategy starts afresh."""
    from ..study.spec import load_study
    from ..tune.sets import load_set, make_target

    train = load_set([str(p) for p in protocol.train], "tuning.train", specs)
    targets = {spec: make_target(spec, train) for spec in specs}  # every strategy checked before any run
    load_study(protocol.study, strategies=specs)
    out: dict[str, dict] = {}
    for spec in specs:
        name = resolve(spec).name
        if resume:
            kept = read_result(out_dir, name, ident, "--out")
            if kept is not None and kept.get("spec") == spec:
                out[name] = kept
                continue
        out[name] = _one(protocol, ident, targets[spec], train, out_dir, executor, resume)
        write_atomic(result_path(out_dir, name), json.dumps(out[name], indent=2, allow_nan=False) + "\n")
        if on_done is not None:
            on_done(name)
    return out


def _one(protocol: Protocol, ident: dict, target, train, out_dir: Path, executor, resume: bool) -> dict:
    from ..study.execute import run_study
    from ..study.spec import load_study
    from ..study.summary import summarize
    from ..tune.objective import parse_objective
    from ..tune.tuner import STORAGE_NAME, Settings, tune

    folder = out_dir / "strategies" / target.name
    tdir, sdir = folder / "tuning", folder / "study"
    if not resume and folder.exists():
        shutil.rmtree(folder)
    tdir.mkdir(parents=True, exist_ok=True)
    sdir.mkdir(parents=True, exist_ok=True)
    settings = Settings(parse_objective(protocol.objective), protocol.budget, protocol.seed, protocol.batch,
                        protocol.startup_trials)
    t0 = time.perf_counter()
    doc = tune([target], train, settings, tdir, executor)
    t1 = time.perf_counter()
    s = doc["strategies"][target.name]
    best = s["best"]
    default = next(tr["objective"] for tr in s["trials"] if tr["number"] == 0)
    overrides = {target.override_key(k): v for k, v in best["params"].items()}
    study = load_study(protocol.study, strategies=[target.spec], overrides=overrides)
    plan, table = run_study(study, sdir, executor=executor.kind, jobs=executor.jobs, address=executor.address,
                            resume=resume, engine=executor.engine)
    summary = summarize(plan, table)
    t2 = time.perf_counter()
    keys = ("sample", *protocol.metrics, "stable", "failed", "stop_reason")
    records = [{k: r[k] for k in keys} for r in table.to_pylist()]
    return {
        "format": RESULT_FORMAT,
        "protocol": ident,
        "strategy": target.name,
        "spec": target.spec,
        "builtin": target.spec in builtin_names(),
        "tuning": {
            "space": s["space"],
            "defaults": s["defaults"],
            "best": best,
            "default_objective": default,
            "trials": s["trials_done"],
            "storage": f"strategies/{target.name}/tuning/{STORAGE_NAME}",
        },
        "test": {
            "study": summary["study"],
            "samples": summary["samples"],
            "independent_samples": summary["independent_samples"],
            "sampler": summary["sampler"],
            "seed": summary["seed"],
            "varied": summary["varied"],
            "failures": summary["failures"][target.name],
            "metrics": {m: summary["metrics"][m][target.name] for m in protocol.metrics},
            "records": records,
            "table": f"strategies/{target.name}/study/study.parquet",
        },
        "timing_s": {"tuning": round(t1 - t0, 3), "study": round(t2 - t1, 3)},
    }
