"""The report under construction: its markdown sections, its figures and the paper's claims with verdicts.

Every section module adds to one :class:`Report` (text, figures, claims); the assembler
(:mod:`.build`) puts them in order and writes ``REPORT.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from ..bench.results import save_figure_atomic, source_digest
from .progress import Progress
from .sizes import FULL, ReportSize


@dataclass
class Claim:
    ref: str
    text: str
    measured: str
    verdict: str  # holds / partly / does not hold
    rule: str


@dataclass
class Report:
    out_dir: Path
    size: ReportSize = FULL
    """The studies' base samples and the runs' length (:mod:`.sizes`)."""
    fresh: bool = False
    """Recompute every study and tuning (:mod:`.stage_reuse`) even where its recorded inputs match."""
    progress: Progress = field(default_factory=lambda: Progress(enabled=False))
    """Where the stages are shown (:mod:`.progress`); silent by default."""
    sections: list[str] = field(default_factory=list)
    claims: list[Claim] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)
    opening: list[str] = field(default_factory=list)
    """What the report opens with, right after its header (the answer), whenever it is computed."""

    @property
    def short_runs(self) -> bool:
        """The runs are short (1.5 s, contact stage 0.5 s: a smoke test)."""
        return self.size.short_runs

    @cached_property
    def code_sha256(self) -> str:
        """The package's :func:`~fuzzy_foaic.bench.results.source_digest`, read once per report
        (every reused stage records it)."""
        return source_digest()

    def save(self, fig, name: str) -> str:
        """Write ``fig`` as ``name`` in the report's folder (closing it); return ``name`` (a link)."""
        import matplotlib.pyplot as plt

        fig.tight_layout(rect=(0, 0, 1, 0.96))
        try:
            save_figure_atomic(fig, self.out_dir / name, dpi=110, bbox_inches="tight")
        finally:
            plt.close(fig)
        self.figures.append(name)
        return name

    def figure(self, fig, name: str, caption: str) -> None:
        """Write ``fig`` as ``name`` and show it here with its caption."""
        self.save(fig, name)
        self.sections.append(f"![{caption}]({name})\n\n*{caption}*\n")

    def text(self, markdown: str) -> None:
        self.sections.append(markdown.rstrip() + "\n")

    def claim(self, ref: str, text: str, measured: str, verdict: str, rule: str) -> None:
        self.claims.append(Claim(ref, text, measured, verdict, rule))
