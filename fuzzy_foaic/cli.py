"""Command line: ``fuzzy-foaic`` (also ``python -m fuzzy_foaic``)."""

from __future__ import annotations

import argparse
import sys

from . import __version__
from .strategies import REGISTRY


def _list(args: argparse.Namespace) -> int:
    print("strategies:")
    for spec in REGISTRY.values():
        print(f"  {spec.name:<14} {spec.title:<14} {spec.reference}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fuzzy-foaic", description=__doc__)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command")
    p_list = sub.add_parser("list", help="list the registered strategies")
    p_list.set_defaults(func=_list)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
