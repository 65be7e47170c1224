"""Drawing helpers shared by the report's figures: force panels that tell overlapping curves apart.

Also pyplot on the Agg backend, one legend outside the panels, and the caption sentences
naming the curves that coincide.
"""

from __future__ import annotations

import numpy as np

from ..bench.records import RunResult

COINCIDE_N = 1e-9
"""Two force curves closer than this at every sample [N] are reported as coinciding."""
OVERLAP_FRACTION = 0.01
"""Two curves closer than this fraction of a panel's force range (about a line width) at every
sample cannot be told apart there."""
OVERLAP_SHARE = 0.8
"""Curves that cannot be told apart on at least this share of a panel's samples are drawn with
different line styles and named in the caption."""
OVERLAY_STYLES = ("--", ":", "-.")
"""Line styles of curves drawn over an identical earlier one (which keeps its solid line)."""


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def overlapping(curves: list[np.ndarray], tol: float, share: float = OVERLAP_SHARE) -> list[tuple[int, int, float, float]]:
    """``(i, j, fraction, max |f_i - f_j|)`` for each curve ``j`` within ``tol`` of an earlier
    curve ``i`` on at least ``share`` of the samples (the first such ``i``; same length; NaN
    counts as apart): ``fraction`` is the share of samples within ``tol``."""
    pairs = []
    for j, fj in enumerate(curves):
        for i in range(j):
            fi = curves[i]
            if len(fi) == len(fj) and len(fi):
                d = np.abs(fi - fj)
                within = float(np.mean(d < tol))  # False for NaN
                if within >= share:
                    pairs.append((i, j, within, float(np.max(d))))
                    break
    return pairs


def force_panels(
    ax_contact, ax_track, results: list[RunResult], contact_stage_s: float, colors=None, labels=None, overlap_fraction: float = OVERLAP_FRACTION
) -> list[tuple]:
    """Contact and tracking stages of ``f_e`` with ``f_d``.

    In each panel a curve that cannot be told from an earlier one (within
    ``overlap_fraction`` of the panel's force range on :data:`OVERLAP_SHARE` of its
    samples; with 0, only identical curves, within :data:`COINCIDE_N`) is drawn
    over it dashed (then dotted, dash-dotted) with markers, the earlier one wider and
    paler. Returns those pairs as ``(stage, earlier label, later label, share of the samples
    within the tolerance, the tolerance [N], max |difference| [N])``.
    """
    names = [labels[i] if labels else r.spec.label for i, r in enumerate(results)]
    ref = results[0]
    found = []
    for ax, stage, in_stage in ((ax_contact, "contact", True), (ax_track, "tracking", False)):
        masks = [(r.traces["t"] <= contact_stage_s) == in_stage for r in results]
        curves = [r.traces["f_e"][m] for r, m in zip(results, masks)]
        finite = [c[np.isfinite(c)] for c in curves if np.isfinite(c).any()]
        span = float(np.ptp(np.concatenate(finite))) if finite else 0.0
        tol = max(overlap_fraction * span, COINCIDE_N)
        pairs = overlapping(curves, tol, OVERLAP_SHARE if overlap_fraction > 0 else 1.0)
        over = {j: k for k, (_, j, _, _) in enumerate(pairs)}
        under = {i for i, _, _, _ in pairs}
        for i, (r, m) in enumerate(zip(results, masks)):
            color = (colors or {}).get(r.spec.label) if colors else None
            if i in over:
                style = {"ls": OVERLAY_STYLES[over[i] % len(OVERLAY_STYLES)], "lw": 1.3, "marker": "o", "ms": 3,
                         "markevery": max(1, int(m.sum()) // 12)}  # fmt: skip
            else:
                style = {"ls": "-", "lw": 2.8 if i in under else (1.2 if in_stage else 1.0), "alpha": 0.5 if i in under else 1.0}
            ax.plot(r.traces["t"][m], r.traces["f_e"][m], color=color, label=names[i], **style)
        sel = (ref.traces["t"] <= contact_stage_s) == in_stage
        ax.plot(ref.traces["t"][sel], ref.traces["f_d"][sel], "k--", lw=1.0, label="f_d")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("f_e [N]")
        ax.grid(alpha=0.3)
        found += [(stage, names[i], names[j], share, tol, d) for i, j, share, d in pairs]
    ax_contact.set_title("contact stage")
    ax_track.set_title("tracking stage")
    return found


def legend_outside(fig, ax, fontsize: float = 8) -> None:
    """One legend for the whole figure (the handles of ``ax``), right of the panels, off the data."""
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.0, 0.95), fontsize=fontsize, frameon=False)


def coincidence_note(found: dict[str, list[tuple]]) -> str:
    """Caption sentences naming the curves that coincide or overlap (``found``: panel row ->
    what :func:`force_panels` returned), or ''."""
    pairs: dict[tuple[str, str], dict] = {}
    for row, items in found.items():
        for stage, a, b, _share, _tol, d in items:
            entry = pairs.setdefault((a, b), {"where": {}, "max": 0.0})
            entry["where"].setdefault(stage, []).append(row)
            entry["max"] = max(entry["max"], d)
    if not pairs:
        return ""

    def where(entry) -> str:
        return "; ".join(f"{stage} stage of {', '.join(rows)}" for stage, rows in entry["where"].items())

    same = [f"{b} on {a} ({where(e)})" for (a, b), e in pairs.items() if e["max"] < COINCIDE_N]
    near = [f"{b} on {a} ({where(e)}; max |difference| {e['max']:.2g} N)" for (a, b), e in pairs.items() if e["max"] >= COINCIDE_N]
    text = ""
    if same:
        text += f" Identical curves (|difference| < {COINCIDE_N:g} N at every sample): " + ", ".join(same) + "."
    if near:
        text += (
            f" Curves within {100 * OVERLAP_FRACTION:g} % of a panel's force range on at least {100 * OVERLAP_SHARE:g} % "
            "of its samples: " + ", ".join(near) + "."
        )
    return text + " The later curve of each is drawn dashed with markers over the earlier, wider one."
