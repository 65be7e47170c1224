"""Progress of ``make report`` on stderr: one line per stage, or a bar per stage in a terminal.

The report runs for minutes (see the README for the measured time), in a fixed list of stages
(the runs of the figures and sweeps, the stability boundary, each study, the tuning). Where
stderr is not a terminal (a log, CI), each stage is one line, started with what the stage is
expected to take (:func:`~.sizes.expected_s`, from the measured costs of :data:`~.sizes.COSTS`)
and finished, with the seconds it took, when the stage is::

    report [4/7] study onedof-paper-choices: 24576 runs, expected about 9 min ... <seconds> s
    report [5/7] study puma560-paper-choices: 23040 runs, expected a few seconds (finished before: read back) ... <seconds> s (reused)

In a terminal, each stage is a tqdm bar over its runs (or rows, or trials). The stream carries
progress only: the report itself (``REPORT.md``) holds no wall-clock figure.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

STAGES = 7
"""The report's stages: runs, figures, stability boundary, 1-DOF study, PUMA study, tuning, writing."""


class Progress:
    """Counts the report's stages and shows each one on ``stream``."""

    def __init__(self, stages: int = STAGES, stream: TextIO | None = None, enabled: bool = True) -> None:
        self.stages = stages
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.done = 0
        self.started = time.monotonic()

    @property
    def terminal(self) -> bool:
        isatty = getattr(self.stream, "isatty", None)
        return bool(isatty and isatty())

    @contextmanager
    def stage(self, label: str, units: int | None = None, unit: str = "run", expected: str | None = None) -> Iterator[Stage]:
        """One stage: ``units`` items of ``unit`` (None: no count), ``expected`` its expected time in
        words (``about 9 min``; None: not said). Yields the :class:`Stage`, whose ``advance(n)``
        moves the bar and whose ``note`` ends the stage's line."""
        self.done += 1
        head = f"report [{self.done}/{self.stages}] {label}"
        if units is not None:
            head += f": {units} {unit}{'' if units == 1 else 's'}"
        if expected is not None:
            head += f"{',' if units is not None else ':'} expected {expected}"
        st = Stage(head, units, unit, self)
        st.open()
        try:
            yield st
        finally:
            st.close()

    def announce(self, line: str) -> None:
        """A line of its own before the stages (the report's size and its expected time in all)."""
        if self.enabled:
            print(line, file=self.stream, flush=True)

    def finish(self, path) -> None:
        """The closing line: where the report is and how long it took."""
        if self.enabled:
            print(f"report: {path} in {time.monotonic() - self.started:.0f} s", file=self.stream, flush=True)


class Stage:
    """One running stage of :class:`Progress`."""

    def __init__(self, head: str, units: int | None, unit: str, owner: Progress) -> None:
        self.head, self.units, self.unit, self.owner = head, units, unit, owner
        self.note = ""
        """Said at the end of the stage's line (e.g. ``reused``)."""
        self.bar = None
        self.t0 = time.monotonic()

    def open(self) -> None:
        if not self.owner.enabled:
            return
        if self.owner.terminal:
            from tqdm import tqdm

            self.bar = tqdm(total=self.units if self.units is not None else 1, desc=self.head, unit=self.unit,
                            file=self.owner.stream, dynamic_ncols=True, leave=True)  # fmt: skip
        else:
            print(self.head + " ...", end="", file=self.owner.stream, flush=True)

    def advance(self, n: int = 1) -> None:
        """``n`` more items of the stage are done."""
        if self.bar is not None:
            self.bar.update(n)

    def callback(self) -> Callable[[int, int], None]:
        """An ``on_rows(done, total)`` callback (a study's) that moves the bar to ``done``."""

        def on_rows(done: int, total: int) -> None:
            if self.bar is not None:
                self.bar.update(done - self.bar.n)

        return on_rows

    def close(self) -> None:
        if not self.owner.enabled:
            return
        elapsed = time.monotonic() - self.t0
        tail = f" {elapsed:.0f} s" + (f" ({self.note})" if self.note else "")
        if self.bar is not None:
            if self.units is None or self.note:
                self.bar.update(self.bar.total - self.bar.n)
            self.bar.set_postfix_str(self.note or "", refresh=False)
            self.bar.close()
        else:
            print(tail, file=self.owner.stream, flush=True)
