"""The scorecard's files: ``scorecard.md``, the figures (``figures/*.png``) and the self-contained
``scorecard.html`` (the same tables, the figures inlined as base64 ``data:`` URIs, no network)."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from ..bench.results import write_atomic
from ..study.summary import save_figure
from .protocol import label, short
from .scorecard import num, pct_ci

FIGURES = ("iqm.png", "profiles.png")
CAPTIONS = {
    "iqm.png": "Interquartile mean of each metric on the test samples (black mark) and its 95 % bootstrap "
               "interval (bar): red the evaluated strategies, blue the built-ins; lower is better. A panel "
               "without values says so.",
    "profiles.png": "Performance profiles: per metric, the fraction of the test samples whose value is at most "
                    "tau (a failed run never counts); higher and further left is better.",
}
"""The caption of each figure, in the Markdown and the HTML scorecards."""
NO_VALUES = "no values"


def _n(v, digits: int = 3) -> str:
    return num(v, digits, "-")


def _ci(pair, digits: int = 3) -> str:
    lo, hi = pair
    if lo is None or hi is None:
        return "-"
    return f"[{num(lo, digits)}, {num(hi, digits)}]"


def iqm_cell(agg: dict) -> str:
    """``IQM [lo, hi]``; ``-`` without a value, the IQM alone without an interval."""
    ci = _ci(agg["iqm_ci"])
    return _n(agg["iqm"]) + (f" {ci}" if agg["iqm"] is not None and ci != "-" else "")


def failures_cell(f: dict) -> str:
    """``1/4 failed: 25 % [5 %, 70 %]``: the count, then the rate and its 95 % Wilson interval."""
    return f"{f['failed']}/{f['n']} failed: {pct_ci(f['rate'], f['ci'])}"


def _iqm_rows(card: dict, stats: dict, names: list[str], metrics: list[str]) -> list[list[str]]:
    return [[n, "built-in" if card["strategies"][n]["builtin"] else "evaluated",
             *(iqm_cell(stats[n]["metrics"][m]) for m in metrics), failures_cell(stats[n]["failures"])] for n in names]


def tables(card: dict) -> list[tuple[str, str, list[str], list[list[str]]]]:
    """The scorecard's tables as ``(title, note, header, rows)``, shared by Markdown and HTML."""
    names = list(card["strategies"])
    metrics = card["settings"]["score"]["metrics"]
    parts = card.get("parts", {})
    note = ("Per metric (lower is better) the interquartile mean and its 95 % percentile-bootstrap interval "
            "(seeded), `-` where no run gave a value; failed runs: count, rate and 95 % Wilson interval.")
    pooled = f" (pooled over {', '.join(parts)})" if parts else ""
    out = [(f"Interquartile mean on the test samples{pooled}", note, ["strategy", "kind", *metrics, "failed runs"],
            _iqm_rows(card, card["strategies"], names, metrics))]
    for part, sec in parts.items():
        out.append((f"Interquartile mean on the test samples: {part}", note + f" The test samples of {part} only.",
                    ["strategy", "kind", *metrics, "failed runs"], _iqm_rows(card, sec["strategies"], names, metrics)))
    builtins = [n for n in names if card["strategies"][n]["builtin"]]
    sections = [("", card["strategies"])] + [(f": {part}", sec["strategies"]) for part, sec in parts.items()]
    for n in names:
        if card["strategies"][n]["builtin"] and n not in card["evaluated"]:
            continue
        for where, stats in sections:  # the pooled test set (or the one study), then each part
            bt = stats[n]["better_than"]
            if not bt:
                continue
            rows = [[b, *(pct_ci(bt[b][m]["rate"], bt[b][m]["ci"]) for m in metrics)] for b in builtins if b in bt]
            out.append((f"P({n} better than each built-in){where or pooled}",
                        "Fraction of the common test samples where it is lower (ties half; a failed run or a missing "
                        "value is the worst), with its 95 % Wilson interval.",
                        ["built-in", *metrics], rows))
    rows = []
    for n in names:
        t = card["strategies"][n]["tuned"]
        vals = ", ".join(f"{k} = {v:.4g} ({t['defaults'][k]:.4g})" for k, v in t["params"].items())
        rows.append([n, str(t["trials"]), _n(t["default_objective"], 4), _n(t["objective"], 4), str(t["trial"]), vals])
    out.append(("Tuned parameters",
                f"Equal budget: {card['settings']['tuning']['budget']} trials each on the training set, objective "
                f"`{card['settings']['tuning']['objective']}` (lower is better); trial 0 is the default.",
                ["strategy", "trials", "default objective", "tuned objective", "best trial", "tuned values (default)"],
                rows))
    return out


def _sentences(card: dict) -> list[str]:
    return [card["sentences"][n][m] for n in card["evaluated"] for m in card["settings"]["score"]["metrics"]]


def markdown(card: dict, figures: list[str]) -> str:
    p = card["protocol"]
    lines = [f"# Scorecard: protocol {short(p)}\n",
             f"Protocol {label(p)}, hash `{p['hash']}`; code digest "
             f"`{p['code']['sha256'][:16]}` (every file of the package).\n"]
    lines += ["## Where it stands\n", *[f"- {s}" for s in _sentences(card)], ""]
    for title, note, header, rows in tables(card):
        lines += [f"## {title}\n", note + "\n", "| " + " | ".join(header) + " |",
                  "|" + "---|" * len(header), *["| " + " | ".join(r) + " |" for r in rows], ""]
    lines.append("## Figures\n")
    for f in figures:
        lines += [f"![{f}](figures/{f})\n", f"*{CAPTIONS.get(f, f)}*\n"]
    return "\n".join(lines) + "\n"


def write_figures(out_dir: Path, card: dict) -> list[str]:
    """``figures/iqm.png`` (IQM and interval per metric) and ``figures/profiles.png`` (performance profiles)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = out_dir / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    names = list(card["strategies"])
    metrics = card["settings"]["score"]["metrics"]
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 0.45 * len(names) + 1.4), squeeze=False)
    for ax, m in zip(axes[0], metrics):
        for i, n in enumerate(names):
            a = card["strategies"][n]["metrics"][m]
            if a["iqm"] is None:
                continue
            lo, hi = a["iqm_ci"]
            lo, hi = (a["iqm"], a["iqm"]) if lo is None else (lo, hi)
            ax.plot([lo, hi], [i, i], color="C0" if card["strategies"][n]["builtin"] else "C3", lw=3)
            ax.plot([a["iqm"]], [i], "k|", ms=10)
        ax.set_yticks(range(len(names)), names if ax is axes[0][0] else [""] * len(names))
        ax.invert_yaxis()
        ax.set_title(m, fontsize=9)
        if all(card["strategies"][n]["metrics"][m]["iqm"] is None for n in names):
            _no_values(ax)
    fig.suptitle("interquartile mean, 95 % bootstrap interval (lower is better)", fontsize=9)
    save_figure(fig, folder / "iqm.png")
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.0), squeeze=False)
    for ax, m in zip(axes[0], metrics):
        prof = card["profiles"][m]
        for n in names:
            ax.step(prof["taus"], prof["fraction"][n], where="post", label=n,
                    lw=2.2 if not card["strategies"][n]["builtin"] else 1.2)
        ax.set_xlabel(f"tau ({m})", fontsize=8)
        ax.set_ylim(-0.02, 1.02)
        if not any(x == x and x > 0 for n in names for x in prof["fraction"][n]):  # NaN or 0 everywhere
            _no_values(ax)
    axes[0][0].set_ylabel("fraction of samples <= tau")
    axes[0][-1].legend(fontsize=7, loc="lower right")
    fig.suptitle("performance profiles on the test samples (higher is better)", fontsize=9)
    save_figure(fig, folder / "profiles.png")
    return list(FIGURES)


def _no_values(ax) -> None:
    ax.text(0.5, 0.5, NO_VALUES, transform=ax.transAxes, ha="center", va="center", fontsize=10, color="0.4")


def _html_table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


STYLE = ("body{font-family:sans-serif;max-width:70em;margin:1em auto;padding:0 1em;color:#222}"
         "table{border-collapse:collapse;margin:.5em 0 1.5em}th,td{border:1px solid #bbb;padding:.25em .5em;"
         "font-size:.9em}th{background:#eee}img{max-width:100%}code{background:#f4f4f4}")


def page(title: str, intro: list[str], sections: list[tuple[str, str, list[str], list[list[str]]]],
         images: dict[str, bytes], bullets: list[str] = (), captions: dict[str, str] | None = None) -> str:
    """A whole HTML document: no script, no external resource (images as ``data:`` URIs)."""
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>", *[f"<p>{html.escape(t)}</p>" for t in intro]]
    if bullets:
        parts.append("<h2>Where it stands</h2><ul>" + "".join(f"<li>{html.escape(b)}</li>" for b in bullets) + "</ul>")
    for t, note, header, rows in sections:
        parts += [f"<h2>{html.escape(t)}</h2>", f"<p>{html.escape(note)}</p>", _html_table(header, rows)]
    if images:
        parts.append("<h2>Figures</h2>")
    for name, data in images.items():
        uri = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
        parts.append(f'<figure><img src="{uri}" alt="{html.escape(name)}"><figcaption>'
                     f"{html.escape((captions or {}).get(name, name))}</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_html(out_dir: Path, card: dict, figures: list[str]) -> Path:
    p = card["protocol"]
    intro = [f"Protocol {label(p)}, hash {p['hash']}; code digest {p['code']['sha256']}."]
    images = {f: (out_dir / "figures" / f).read_bytes() for f in figures}
    path = out_dir / "scorecard.html"
    write_atomic(path, page(f"Scorecard: protocol {short(p)}", intro, tables(card), images, _sentences(card), CAPTIONS))
    return path
