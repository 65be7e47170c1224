"""The report's claims section: the table of the paper's claims, each with its measured figure, verdict and rule."""

from __future__ import annotations

from .document import Report


def claims_table(rep: Report) -> str:
    """The "Claims of the paper, checked" section (markdown) over every claim the sections made."""
    verdicts = {"holds": 0, "partly": 0, "does not hold": 0}
    for c in rep.claims:
        verdicts[c.verdict] += 1
    lines = [
        "## Claims of the paper, checked\n",
        f"{verdicts['holds']} hold, {verdicts['partly']} partly, {verdicts['does not hold']} do not hold "
        f"(of {len(rep.claims)}). Each verdict follows the stated rule from the measured figure.\n",
        "| # | section | claim | measured here | verdict | rule |",
        "|---:|---|---|---|---|---|",
    ]
    for i, c in enumerate(rep.claims, 1):
        lines.append(f"| {i} | {c.ref} | {c.text} | {c.measured} | **{c.verdict}** | {c.rule} |")
    return "\n".join(lines) + "\n"
