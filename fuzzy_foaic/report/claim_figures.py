"""The figures of the claims under uncertainty: each claim's hold fraction against the key that decides
it, and every claim's hold fraction side by side.

A claim whose outcome has a deciding key (:mod:`.deciding_key`) gets ``fig_claim_<plant>_<n>.png``
(``<plant>`` ``onedof`` or ``puma560``, ``<n>`` the claim's row in its study's table from 1, the
headline last), linked from that row: the fraction of the independent samples in which the claim
holds within each level of the key (each choice of a choice key; the quartiles of a numeric key's
drawn values), with 95 % Wilson bars and each level's sample count. ``fig_claims_uncertainty.png``
shows every claim's fraction.
"""

from __future__ import annotations

import numpy as np

from ..study.spec import toml_repr
from ..study.stats import wilson_interval
from .plotting import pyplot

FRACTIONS_FIGURE = "fig_claims_uncertainty.png"


def claim_figure_name(plant: str, row: int) -> str:
    """The file of the claim in row ``row`` (from 1) of the table of the study on ``plant``."""
    return f"fig_claim_{plant}_{row}.png"


def key_levels(dist, drawn: list) -> list[tuple[str, np.ndarray]]:
    """The levels of a varied key over ``drawn`` (its value in each sample): each choice of a
    choice key; the quartiles of a numeric key's drawn values (empty levels left out). Each level:
    ``(label, mask over the samples)``."""
    if dist.kind == "choice":
        levels = [(f"= {toml_repr(opt)}", np.array([x == opt for x in drawn], dtype=bool)) for opt in dist.args]
    else:
        x = np.asarray(drawn, dtype=float)
        edges = np.quantile(x, [0.0, 0.25, 0.5, 0.75, 1.0])
        levels = []
        for i in range(4):
            lo, hi = edges[i], edges[i + 1]
            mask = (x >= lo) & (x <= hi) if i == 0 else (x > lo) & (x <= hi)
            levels.append((f"{lo:.3g} .. {hi:.3g}", mask))
    return [(label, m) for label, m in levels if m.any()]


def hold_by_level(levels: list[tuple[str, np.ndarray]], held: np.ndarray) -> list[tuple[str, float, float, float, int]]:
    """Per level: ``(label, fraction, Wilson low, Wilson high, samples)`` of the 0/1 outcome ``held``."""
    out = []
    for label, mask in levels:
        n = int(mask.sum())
        k = float(np.asarray(held, dtype=float)[mask].sum())
        lo, hi = wilson_interval(k, n)
        out.append((label, k / n, lo, hi, n))
    return out


def outcome_by_key_figure(claim_text: str, key: str, rows: list[tuple[str, float, float, float, int]]):
    """The claim's hold fraction per level of ``key`` (rows of :func:`hold_by_level`) with Wilson bars."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    x = np.arange(len(rows))
    frac = np.array([r[1] for r in rows])
    err = np.array([[r[1] - r[2] for r in rows], [r[3] - r[1] for r in rows]])
    ax.bar(x, frac, yerr=err, capsize=4, color="tab:blue")
    for xi, r in zip(x, rows):
        ax.annotate(f"n = {r[4]}", (xi, 0.02), ha="center", fontsize=8, color="white" if r[1] > 0.1 else "k")
    ax.set_xticks(x, [r[0] for r in rows], fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_xlabel(f"{key} (each choice, or a quartile of the drawn values)")
    ax.set_ylabel("fraction of samples it holds in")
    ax.grid(alpha=0.3, axis="y")
    fig.suptitle(claim_text if len(claim_text) < 80 else claim_text[:77] + "...", fontsize=9)
    return fig


def linked_cell(rep, decision, dist, drawn: list, held: np.ndarray, claim_text: str, name: str) -> str:
    """A decided key's cell linked to its figure: the figure of ``held`` (the claim's 0/1 outcome over
    the samples where the key took ``drawn``) by level of the key (``dist``), written as ``name``
    into ``rep``'s folder."""
    rows = hold_by_level(key_levels(dist, drawn), held)
    return f"[{decision.cell()}]({rep.save(outcome_by_key_figure(claim_text, decision.key, rows), name)})"


def fractions_figure(fractions):
    """Every claim's hold fraction (rows ``(claim, fraction, low, high, n)``) with its Wilson interval."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 0.45 * len(fractions) + 1.2))
    y = np.arange(len(fractions))[::-1]
    vals = [f for _, f, *_ in fractions]
    err = np.array([[f - lo, hi - f] for _, f, lo, hi, _ in fractions]).T
    colors = ["tab:green" if c.ref == "headline" else ("tab:orange" if c.ref.startswith("4.3") else "tab:blue") for c, *_ in fractions]
    ax.barh(y, vals, xerr=err, capsize=3, color=colors)
    ax.set_yticks(y, [c.text if len(c.text) < 60 else c.text[:57] + "..." for c, *_ in fractions], fontsize=7)
    ax.set_xlim(0, 1)
    ax.axvline(0.5, color="k", lw=0.5, ls=":")
    ax.set_xlabel("fraction of the independent samples in which the claim holds (blue: 1-DOF, orange: PUMA 560)")
    ax.grid(alpha=0.3, axis="x")
    return fig
