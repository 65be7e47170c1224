"""``fuzzy-foaic study FILE [--strategy NAME ...] [--executor local|ray] [--address ADDR] [--jobs N]
[--out DIR] [--resume] [--samples N] [--sampler NAME] [--seed N] [--engine batch|run] [--set KEY=VALUE ...]``."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from .._options import add_backend_options, backend_option, folder_option, jobs_option, whole_option
from ..assets import scenarios_dir
from ..bench.results import ensure_writable, lock_output
from ..bench.runner import default_jobs, max_jobs
from ..scenario import ScenarioError, check_input_path, parse_override
from .cluster import add_connect_timeout, wait_for_cluster


def study_path(name: str) -> Path:
    """A path, or a shipped study by name (``onedof-paper-choices``, ``studies/onedof-paper-choices.toml``)."""
    p = check_input_path(name)
    if p.is_file():
        return p
    stem = p.name[:-5] if p.name.endswith(".toml") else p.name
    shipped = scenarios_dir() / "studies" / f"{stem}.toml"
    if shipped.is_file():
        return shipped
    scenario = scenarios_dir() / f"{stem}.toml"
    if len(p.parts) == 1 and scenario.is_file():  # a shipped scenario's name: load_study says it is no study
        return scenario
    return p  # load_study reports a missing file


STUDY_FILES = ("study.parquet", "summary.md", "summary.json", "profiles.png", "rank_first.png", "sobol.png")
"""What a study writes in its folder."""


def list_studies() -> None:
    """Print the shipped studies (``scenarios/studies/*.toml``) for ``fuzzy-foaic list``."""
    from .spec import load_study

    folder = scenarios_dir()
    paths = sorted((folder / "studies").glob("*.toml"))
    if not paths:
        return
    print("studies (fuzzy-foaic study FILE):")
    rows = [(path.relative_to(folder).as_posix(), load_study(path).scenario.description) for path in paths]
    width = max(len(name) for name, _ in rows)
    for name, description in rows:
        print(f"  {name:<{width}} {description}")


def add_study_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``study`` command to the CLI's subparsers."""
    p = subparsers.add_parser(
        "study",
        help="Monte Carlo robustness / sensitivity study: every strategy on the same N sampled scenarios",
    )
    p.add_argument("file", help="study file (a scenario with [study] and [study.vary]), or a shipped study's name")
    p.add_argument("--strategy", action="append", metavar="NAME", help="compare only these strategies (repeatable)")
    p.add_argument("--executor", choices=("local", "ray"), default="local", help="local process pool (default) or Ray")
    p.add_argument(
        "--address", metavar="ADDR", help="with --executor ray: join this cluster (auto, ray://HOST:10001, HOST:6379)"
    )
    add_connect_timeout(p)
    p.add_argument(
        "--jobs", type=jobs_option, default=default_jobs(), help=f"worker processes, 1 to {max_jobs()} (default: cores)"
    )
    p.add_argument("--out", type=folder_option, metavar="DIR", help="output folder (default: results/<study name>)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted study in --out: run only missing rows")
    p.add_argument(
        "--engine",
        choices=("batch", "run"),
        default="batch",
        help="batch: the runs of a batch in lockstep (default, faster); run: one run after the other (the same table)",
    )
    add_backend_options(p)
    p.add_argument("--samples", type=whole_option(1), metavar="N", help="override study.samples")
    p.add_argument("--sampler", metavar="NAME", help="override study.sampler (sobol, lhs, random, saltelli, morris)")
    p.add_argument("--seed", type=whole_option(0, 2**32 - 1), metavar="N", help="override study.seed")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key of the base scenario")
    p.set_defaults(func=study_command)
    return p


def study_command(args: argparse.Namespace) -> int:
    # scipy, pyarrow and the simulators load here, not when the parser is built (every CLI start)
    from .execute import TABLE_NAME, StudyRunError, run_study
    from .spec import load_study
    from .summary import write_summary

    """Run the study; exit 0 when every row ran (failed runs are data, not errors)."""
    if args.address and args.executor != "ray":
        raise ScenarioError("--address: only with --executor ray")
    overrides = dict(parse_override(s) for s in args.set or [])
    backend = backend_option(args)
    study = load_study(study_path(args.file), samples=args.samples, strategies=args.strategy, overrides=overrides,
                       sampler=args.sampler, seed=args.seed)
    out_dir = Path(args.out) if args.out else Path("results") / study.name
    out_dir = ensure_writable(out_dir.absolute(), STUDY_FILES)  # checked, and absolute, before any run
    try:
        wait_for_cluster(args.address, args.connect_timeout)  # a bounded wait, before Ray's own unbounded one
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"interrupted ({signal.Signals(signum).name}): while waiting for --address {args.address}; "
              "nothing run", file=sys.stderr)  # fmt: skip
        return 128 + signum
    try:
        with lock_output(out_dir):  # one command at a time in a folder
            plan, table = run_study(
                study,
                out_dir,
                executor=args.executor,
                jobs=args.jobs,
                address=args.address,
                resume=args.resume,
                progress=sys.stderr.isatty(),
                engine=args.engine,
                backend=backend,
            )
            summary = write_summary(out_dir, plan, table)
    except StudyRunError as exc:
        print(f"error: {exc} (the finished rows are in {out_dir / TABLE_NAME}; --resume continues)", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:  # Ctrl-C, or a signal the CLI turns into one (it carries .signum)
        signum = getattr(exc, "signum", signal.SIGINT)
        path, done, total = getattr(exc, "study_rows", (out_dir / TABLE_NAME, 0, 0))
        print(
            f"interrupted ({signal.Signals(signum).name}): {path} keeps the {done} of {total} runs that finished; "
            "the same command with --resume runs the others",
            file=sys.stderr,
        )
        return 128 + signum
    _print_digest(summary)
    figures = ", ".join(str(out_dir / f) for f in summary.get("figures", ()))
    print(
        f"wrote {out_dir / TABLE_NAME} ({table.num_rows} rows), {out_dir / 'summary.md'}, {out_dir / 'summary.json'}"
        + (f", {figures}" if figures else "")
    )
    return 0


def _print_digest(summary: dict) -> None:
    names = summary["strategies"]
    n, independent = summary["samples"], summary["independent_samples"]
    among = f" ({independent} independent: the failures and P(first) are over those)" if independent != n else ""
    print(f"study {summary['study']}: {n} samples x {len(names)} strategies{among}")
    print("  P(first) <metric>: the share of samples on which the strategy ranks first (lowest) on that metric")
    metrics = list(summary["ranking"])
    heads = [f"P(first) {m}" for m in metrics]
    width = max(len("strategy"), *(len(s) for s in names))
    print(f"  {'strategy':<{width}} {'failed':>9} " + " ".join(f"{h:>{max(len(h), 8)}}" for h in heads).rstrip())
    for s in names:
        f = summary["failures"][s]
        cells = " ".join(f"{summary['ranking'][m]['first'][s]['p']:>{max(len(h), 8)}.3f}" for m, h in zip(metrics, heads))
        print(f"  {s:<{width}} {str(f['failed']) + '/' + str(f['n']):>9} {cells}")
