"""``fuzzy-foaic tune --strategy NAME [--strategy ...] --train SET ... --test SET ... --budget N
[--objective EXPR] [--seed S] [--batch B] [--startup-trials K] [--executor local|ray] [--address ADDR] [--engine batch|run]
[--jobs N] [--out DIR] [--set KEY=VALUE ...]``.

Rerunning the same command on the same ``--out`` resumes an interrupted tuning (a larger
``--budget`` tops every strategy up to it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .._options import add_backend_options, backend_option, folder_option, jobs_option, whole_option
from ..bench.results import OutputError, ensure_writable, lock_output
from ..bench.runner import default_jobs, max_jobs
from ..control.registry import resolve
from ..study.cluster import add_connect_timeout, wait_for_cluster
from .fragment import add_params_option

__all__ = ["add_params_option", "add_tune_parser", "list_tuning_sets", "tune_command"]

DEFAULT_OUT = "results/tuning"
MAX_TRIALS = 10_000
"""Largest ``--budget`` (and ``--startup-trials``): trials per strategy, each a run of the training set."""
MAX_BATCH = 256
"""Largest ``--batch``: trials asked together."""


def list_tuning_sets() -> None:
    """Print the shipped tuning sets (``scenarios/tuning/<set>/*.toml``) for ``fuzzy-foaic list``."""
    from ..assets import scenarios_dir
    from ..scenario import load_scenario

    folder = scenarios_dir()
    paths = sorted((folder / "tuning").glob("*/*.toml"))
    if not paths:
        return
    print("tuning sets (fuzzy-foaic tune --train tuning/train --test tuning/test):")
    rows = [(path.relative_to(folder).as_posix(), load_scenario(path).description) for path in paths]
    width = max(len(name) for name, _ in rows)
    for name, description in rows:
        print(f"  {name:<{width}} {description}")


def add_tune_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``tune`` command to the CLI's subparsers."""
    from .objective import DEFAULT_OBJECTIVE, PENALTY

    p = subparsers.add_parser(
        "tune",
        help="tune every strategy with the same Optuna budget on training scenarios; compare on held-out ones",
        description="Equal-budget tuning (docs/tuning.md). SET: a scenario or study file, a folder of them, "
        "or a name in scenarios/ (e.g. tuning/train).",
    )
    p.add_argument("--strategy", action="append", required=True, metavar="NAME",
                   help="a strategy to tune (repeatable): a built-in, an entry point or module:attr")
    p.add_argument("--train", nargs="+", action="extend", required=True, metavar="SET", help="the training set")
    p.add_argument("--test", nargs="+", action="extend", required=True, metavar="SET", help="the held-out test set")
    p.add_argument("--budget", type=whole_option(1, MAX_TRIALS), required=True, metavar="N",
                   help="trials per strategy (the same for all)")
    p.add_argument("--objective", default=DEFAULT_OBJECTIVE, metavar="EXPR",
                   help=f"metric expression to minimize (default: {DEFAULT_OBJECTIVE!r}; failed runs: {PENALTY:g})")
    p.add_argument("--seed", type=whole_option(0, 2**32 - 1), default=0, help="sampler seed (default 0)")
    p.add_argument("--batch", type=whole_option(1, MAX_BATCH), default=4, metavar="B",
                   help="trials per ask/tell batch, run in parallel (default 4; part of the result)")
    p.add_argument("--startup-trials", type=whole_option(1, MAX_TRIALS), default=10, metavar="K",
                   help="random trials before TPE models the results (default 10)")
    p.add_argument("--executor", choices=("local", "ray"), default="local", help="local process pool (default) or Ray")
    p.add_argument("--address", metavar="ADDR", help="with --executor ray: join this cluster (auto, ray://HOST:10001)")
    add_connect_timeout(p)
    p.add_argument(
        "--engine",
        choices=("batch", "run"),
        default="batch",
        help="batch: a batch's trial runs in lockstep (default, faster); run: one run after the other (the same trials)",
    )
    add_backend_options(p)
    p.add_argument(
        "--jobs", type=jobs_option, default=default_jobs(), help=f"worker processes, 1 to {max_jobs()} (default: cores)"
    )
    p.add_argument("--out", type=folder_option, default=DEFAULT_OUT, metavar="DIR", help=f"output folder (default: {DEFAULT_OUT})")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a key of every training and test scenario, e.g. timing.duration_s=2")
    p.set_defaults(func=tune_command)
    return p


def tune_command(args: argparse.Namespace) -> int:
    """Run the tuning and the comparison; exit 0 when both finished."""
    from ..scenario import ScenarioError, parse_override
    from ..study.execute import StudyRunError
    from .compare import FIGURES
    from .objective import parse_objective
    from .pipeline import run_tuning
    from .tuner import STORAGE_NAME, Settings

    if args.address and args.executor != "ray":
        raise ScenarioError("--address: only with --executor ray")
    backend = backend_option(args)
    names = tuple(f"{resolve(s).name}.toml" for s in args.strategy)
    settings = Settings(parse_objective(args.objective), args.budget, args.seed, args.batch, args.startup_trials)
    files = (STORAGE_NAME, "tuning.json", "comparison.md", "convergence.png", "test_paired.png", *names)
    out_dir = ensure_writable(Path(args.out).absolute(), files)  # checked, and absolute, before any trial
    if (out_dir / STORAGE_NAME).is_symlink():  # Optuna appends to its journal: never through a link
        raise OutputError(f"--out {out_dir}: {out_dir / STORAGE_NAME} is a symbolic link; remove it")
    try:
        wait_for_cluster(args.address, args.connect_timeout)  # a bounded wait, before Ray's own unbounded one
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", 2)
        print(f"interrupted: while waiting for --address {args.address}; nothing run", file=sys.stderr)
        return 128 + signum
    try:
        with lock_output(out_dir):  # one command at a time in a folder
            outcome = run_tuning(
                args.strategy, args.train, args.test, settings, out_dir, args.executor, args.jobs, args.address,
                meta={"command": sys.argv}, overrides=dict(parse_override(x) for x in args.set or []),
                engine=args.engine, backend=backend,
            )
    except StudyRunError as exc:
        print(f"error: {exc} (the finished trials are in {out_dir / STORAGE_NAME}; rerun to resume)", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"interrupted: {out_dir / STORAGE_NAME} keeps the finished trials; rerun the same command to resume",
              file=sys.stderr)
        return 130
    ranking = outcome.doc["test"]["stats"]["ranking"]
    print(f"{'strategy':<16} {'train default':>14} {'train best':>11} {'test default':>13} {'test tuned':>11}")
    for name, s in outcome.doc["strategies"].items():
        default = next(t["objective"] for t in s["trials"] if t["number"] == 0)
        print(f"{name:<16} {default:>14.4g} {s['best']['objective']:>11.4g} "
              f"{ranking['default'][name]['mean_objective']:>13.4g} {ranking['tuned'][name]['mean_objective']:>11.4g}")
    files = ", ".join(str(p) for p in [*outcome.fragments.values(), *(out_dir / f for f in FIGURES), out_dir / STORAGE_NAME])
    print(f"wrote {out_dir / 'tuning.json'}, {outcome.comparison}, {files}")
    return 0
