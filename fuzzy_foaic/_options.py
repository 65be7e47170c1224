"""Command-line option types shared by the CLI's commands (``bench``, ``report``, ``study``, ``tune``)."""

from __future__ import annotations

import argparse
import os

from .bench.runner import max_jobs


def whole_option(minimum: int, maximum: int | None = None, why: str = ""):
    """An argparse ``type``: a whole number in ``[minimum, maximum]`` (no upper end without
    ``maximum``), else one line naming the allowed range (and ``why``, when given)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = minimum - 1
        if value < minimum or (maximum is not None and value > maximum):
            allowed = f"in [{minimum}, {maximum}]" if maximum is not None else f">= {minimum}"
            raise argparse.ArgumentTypeError(f"{text!r} is out of range: allowed whole numbers {allowed}{why}")
        return value

    return parse


def jobs_option(text: str) -> int:
    """``--jobs``: a whole number from 1 to :func:`~fuzzy_foaic.bench.runner.max_jobs`."""
    return whole_option(1, max_jobs(), " (at most 4 worker processes per core)")(text)


def folder_option(text: str) -> str:
    """``--out``: a folder path, not empty (an empty one would mean the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: expected a folder path (use . for the current folder)")
    return text


RUN_TIMEOUT_MAX_S = 86_400.0
"""The longest ``--run-timeout`` [s] (a day)."""


def seconds_option(maximum_s: float):
    """An argparse type for a duration option: seconds in ``(0, maximum_s]``, else one line naming
    the allowed range."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not 0.0 < value <= maximum_s:
            raise argparse.ArgumentTypeError(f"{text!r} is out of range: allowed seconds in (0, {maximum_s:g}]")
        return value

    return parse


timeout_option = seconds_option(RUN_TIMEOUT_MAX_S)
"""``--run-timeout``: seconds of wall-clock time, in ``(0, RUN_TIMEOUT_MAX_S]``."""


def add_backend_options(parser: argparse.ArgumentParser) -> None:
    """``--backend mujoco|warp`` and ``--device cpu|cuda``: the batched engine's physics (``docs/warp.md``)."""
    parser.add_argument(
        "--backend",
        choices=("mujoco", "warp"),
        default="mujoco",
        help="the batched engine's physics: mujoco (C MuJoCo, float64; default) or warp (MuJoCo Warp on a device, "
        "float32; the extra fuzzy_foaic[warp], docs/warp.md)",
    )
    parser.add_argument(
        "--device", choices=("cpu", "cuda"), help="with --backend warp: the Warp device (default: cuda where present)"
    )
    parser.add_argument(
        "--graph", choices=("on", "off"), help="with --backend warp: capture the physics steps as a CUDA graph "
        "(default on; a failed capture steps without one after a warning; docs/warp.md)",
    )
    parser.add_argument(
        "--deterministic", choices=("on", "off"), help="with --backend warp: MuJoCo Warp's deterministic execution "
        "(default on: the same table run to run, at a cost on CUDA; docs/warp.md)",
    )


def backend_option(args: argparse.Namespace) -> str:
    """The checked physics of ``--backend`` and ``--device`` (``mujoco``, ``warp:cpu``, ``warp:cuda``);
    a one-line error for a missing MuJoCo Warp, an absent device or ``--backend warp --engine run``."""
    from .bench.batch import ScenarioError, backend_name, check_backend, check_engine_backend

    backend = backend_name(args.backend, args.device)
    check_engine_backend(getattr(args, "engine", "batch"), backend)
    settings = {"--graph": ("FUZZY_FOAIC_WARP_GRAPH", getattr(args, "graph", None)),
                "--deterministic": ("FUZZY_FOAIC_WARP_DETERMINISTIC", getattr(args, "deterministic", None))}  # fmt: skip
    for option, (_, value) in settings.items():
        if value is not None and args.backend != "warp":
            raise ScenarioError(f"{option} {value}: only with --backend warp")
    checked = check_backend(backend)
    for env, value in settings.values():  # read by the device groups (plants.warp), in this process
        if value is not None:
            os.environ[env] = value
    return checked
