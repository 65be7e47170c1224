"""``fuzzy-foaic evaluate STRATEGY [...] [--protocol NAME] [--builtins] [--baseline DIR]
[--executor local|ray] [--address ADDR] [--jobs N] [--engine batch|run] [--out DIR] [--resume]`` and
``fuzzy-foaic leaderboard DIR [DIR ...] [--out DIR]``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .._options import folder_option, jobs_option
from ..bench.construct import distinct_strategies
from ..bench.results import OutputError, ensure_writable, lock_output, write_atomic
from ..bench.runner import default_jobs, max_jobs
from ..control.registry import builtin_names, resolve
from ..scenario import ScenarioError

DEFAULT_OUT = "results/evaluate"
DEFAULT_PROTOCOL = "v1"


def list_protocols() -> None:
    """Print the shipped protocols and the files each reads, for ``fuzzy-foaic list``."""
    from ..assets import scenarios_dir
    from .protocol import files_read, load_protocol, protocol_path, shipped_protocols

    names = shipped_protocols()
    if not names:
        return
    folder = scenarios_dir().resolve()
    print("protocols (fuzzy-foaic evaluate STRATEGY --protocol NAME):")
    for name in names:
        protocol = load_protocol(protocol_path(name))
        print(f"  {'protocols/' + name + '.toml':<36} {protocol.description}")
        for path in files_read(protocol)[1:]:
            if path.is_relative_to(folder) and "protocols" in path.relative_to(folder).parts:
                print(f"    {path.relative_to(folder).as_posix()}")


def add_evaluate_parsers(subparsers) -> None:
    """Add the ``evaluate`` and ``leaderboard`` commands to the CLI's subparsers."""
    p = subparsers.add_parser(
        "evaluate",
        help="run the standard protocol for a controller and write its scorecard against the six built-ins",
        description="Tune each strategy with the protocol's equal budget, run it on the protocol's held-out study "
        "and compare it with the built-ins (docs/protocol.md). The built-ins' results come from --builtins, once.",
    )
    p.add_argument("strategies", nargs="*", metavar="STRATEGY", help="strategies to evaluate: an entry point name, module:attr, or a plug-in project's folder")
    p.add_argument("--protocol", default=DEFAULT_PROTOCOL, metavar="NAME",
                   help=f"a shipped protocol (v1, smoke) or a protocol file (default: {DEFAULT_PROTOCOL})")
    p.add_argument("--builtins", action="store_true", help="also run the protocol for the six built-ins (into --out)")
    p.add_argument("--baseline", type=folder_option, metavar="DIR",
                   help="the folder of an earlier `evaluate --builtins` to take the built-ins' results from "
                   "(default: --out)")
    p.add_argument("--executor", choices=("local", "ray"), default="local", help="local process pool (default) or Ray")
    p.add_argument("--address", metavar="ADDR", help="with --executor ray: join this cluster (auto, ray://HOST:10001)")
    p.add_argument("--jobs", type=jobs_option, default=default_jobs(),
                   help=f"worker processes, 1 to {max_jobs()} (default: cores)")
    p.add_argument("--engine", choices=("batch", "run"), default="batch",
                   help="batch: a batch's runs in lockstep (default; faster on the arms); run: one run after the "
                   "other (faster for a few short 1-DOF runs); the same numbers")
    p.add_argument("--out", type=folder_option, default=DEFAULT_OUT, metavar="DIR",
                   help=f"output folder (default: {DEFAULT_OUT})")
    p.add_argument("--resume", action="store_true",
                   help="keep the finished strategies in --out and continue an interrupted tuning or study")
    p.set_defaults(func=evaluate_command)

    lb = subparsers.add_parser("leaderboard", help="merge scorecards of the same protocol into one ranked table")
    lb.add_argument("dirs", nargs="+", metavar="DIR", help="folders written by fuzzy-foaic evaluate (or scorecard.json files)")
    lb.add_argument("--out", type=folder_option, default="results/leaderboard", metavar="DIR",
                    help="output folder (default: results/leaderboard)")
    lb.set_defaults(func=leaderboard_command)


def evaluate_command(args: argparse.Namespace) -> int:
    from ..study.execute import StudyRunError
    from ..tune.tuner import Executor
    from .protocol import identity, load_protocol, protocol_path, short
    from .render import markdown, write_figures, write_html
    from .runner import claim_folder, read_result, run_protocol
    from .scorecard import build

    start = time.perf_counter()
    if args.address and args.executor != "ray":
        raise ScenarioError("--address: only with --executor ray")
    if not args.strategies and not args.builtins:
        raise ScenarioError("evaluate: give a STRATEGY to evaluate, or --builtins to compute the built-ins' results")
    builtins = builtin_names()
    args.strategies = [plugin_folder(s) for s in args.strategies]
    for i, spec in enumerate(args.strategies):
        if spec in args.strategies[:i]:
            raise ScenarioError(f"STRATEGY {spec}: named twice")
    names = distinct_strategies(args.strategies, "STRATEGY")  # a plug-in under a built-in's name, two of one name
    for spec in args.strategies:
        resolved = resolve(spec)
        if resolved.source == "builtin" and resolved.name in builtins:
            raise ScenarioError(f"STRATEGY {spec}: a built-in; the built-ins' results come with --builtins")
    if args.builtins and args.baseline:
        raise ScenarioError("--baseline: not with --builtins (the built-ins are computed into --out)")
    protocol = load_protocol(protocol_path(args.protocol))
    ident = identity(protocol)
    out_dir = ensure_writable(Path(args.out))
    try:
        with lock_output(out_dir):
            claim_folder(out_dir, ident, write=False)  # a folder of another protocol is refused before all
            baseline = {}
            if not args.builtins:
                where = Path(args.baseline) if args.baseline else out_dir
                option = "--baseline" if args.baseline else "--out"
                baseline = {b: read_result(where, b, ident, option) for b in builtins}
                missing = [b for b, r in baseline.items() if r is None]
                if missing:
                    raise ScenarioError(
                        f"{option} {where}: no results of the built-ins ({', '.join(missing)}) for protocol "
                        f"{short(ident)}; compute them once: fuzzy-foaic evaluate --builtins --protocol "
                        f"{args.protocol} --out {where}"
                    )
            claim_folder(out_dir, ident)
            with Executor(args.executor, args.jobs, args.address, args.engine) as ex:
                results = run_protocol(protocol, ident, list(args.strategies), out_dir, ex, args.resume,
                                       on_done=_progress)
                if args.builtins:
                    baseline = run_protocol(protocol, ident, builtins, out_dir, ex, args.resume, on_done=_progress)
            results.update(baseline)
            evaluated = names or builtins
            card = build(ident, protocol.settings_doc(), results, evaluated)
            card["timings"]["total_s"] = round(time.perf_counter() - start, 3)
            figures = write_figures(out_dir, card)
            write_atomic(out_dir / "scorecard.json", json.dumps(card, indent=2, allow_nan=False) + "\n")
            write_atomic(out_dir / "scorecard.md", markdown(card, figures))
            html = write_html(out_dir, card, figures)
    except StudyRunError as exc:
        print(f"error: {exc} (rerun with --resume to continue)", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"interrupted: {out_dir} keeps the finished strategies; the same command with --resume continues",
              file=sys.stderr)
        return 130
    for n in evaluated:
        for s in card["sentences"][n].values():
            print(s)
    print(f"wrote {out_dir / 'scorecard.md'}, {out_dir / 'scorecard.json'}, {html}")
    return 0


def plugin_folder(spec: str) -> str:
    """A STRATEGY given as a plug-in project's folder (``examples/pi_force_control``: a
    ``pyproject.toml`` with one ``fuzzy_foaic.strategies`` entry point) as its ``module:attr``,
    the folder (or its ``src/``) put on the import path of this process and of its workers; any
    other STRATEGY as given."""
    import os
    import tomllib

    folder = Path(spec)
    if not (folder.is_dir() and (folder / "pyproject.toml").is_file()):
        return spec
    try:
        project = tomllib.loads((folder / "pyproject.toml").read_text(encoding="utf-8")).get("project", {})
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"STRATEGY {spec}: cannot read its pyproject.toml ({exc})") from None
    eps = project.get("entry-points", {}).get("fuzzy_foaic.strategies", {})
    if not isinstance(eps, dict) or len(eps) != 1 or not all(isinstance(v, str) for v in eps.values()):
        raise ScenarioError(f"STRATEGY {spec}: its pyproject.toml must declare exactly one entry point in "
                            f"[project.entry-points.\"fuzzy_foaic.strategies\"] (found {len(eps)})")
    where = str((folder / "src" if (folder / "src").is_dir() else folder).resolve())
    if where not in sys.path:
        sys.path.insert(0, where)
        os.environ["PYTHONPATH"] = os.pathsep.join(x for x in (where, os.environ.get("PYTHONPATH")) if x)
    return next(iter(eps.values())).replace(" ", "")


def _progress(name: str) -> None:
    if sys.stderr.isatty():
        print(f"  {name}: done", file=sys.stderr)


def leaderboard_command(args: argparse.Namespace) -> int:
    from .leaderboard import merge, read_scorecard, write_leaderboard

    cards = [(d, read_scorecard(d)[1]) for d in args.dirs]
    board = merge(cards)
    try:
        paths = write_leaderboard(Path(args.out), board)
    except OSError as exc:
        raise OutputError(f"--out {args.out}: {exc}") from None
    for i, n in enumerate(board["order"]):
        print(f"{i + 1:>3}  {n}")
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
