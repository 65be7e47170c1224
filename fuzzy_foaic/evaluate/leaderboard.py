"""``fuzzy-foaic leaderboard``: scorecards of one protocol merged into one ranked table
(``leaderboard.md``, ``leaderboard.html``, ``leaderboard.json``); scorecards of different
protocols (another hash: another protocol file or code) are refused."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..bench.results import OutputError, write_atomic
from ..scenario import ScenarioError
from .protocol import short
from .render import iqm_cell, page
from .scorecard import FORMAT


def read_scorecard(where: str) -> tuple[Path, dict]:
    """``DIR/scorecard.json`` (or the file itself), checked to be a scorecard."""
    p = Path(where)
    path = p / "scorecard.json" if p.is_dir() else p
    if not path.is_file():
        raise ScenarioError(f"leaderboard {where}: no scorecard.json there (fuzzy-foaic evaluate --out DIR writes one)")
    try:
        card = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"leaderboard {where}: {path} is not readable JSON ({exc})") from None
    if not isinstance(card, dict) or card.get("format") != FORMAT:
        raise ScenarioError(f"leaderboard {where}: {path} is not a scorecard (format {FORMAT})")
    return path, card


def merge(cards: list[tuple[str, dict]]) -> dict:
    """One ranked table from scorecards of the same protocol hash (the first scorecard naming a
    strategy gives its row): fewer failed test runs first, then the lower IQM of ``rank_by``,
    then the lower mean rank over the metrics."""
    first_where, first = cards[0]
    for where, card in cards[1:]:
        if card["protocol"]["hash"] != first["protocol"]["hash"]:
            raise ScenarioError(
                f"leaderboard: {where} is protocol {short(card['protocol'])} but {first_where} is "
                f"{short(first['protocol'])}; only scorecards of the same protocol hash can be merged"
            )
    metrics = first["settings"]["score"]["metrics"]
    rank_by = first["settings"]["score"]["rank_by"]
    rows: dict[str, dict] = {}
    for where, card in cards:
        for name, s in card["strategies"].items():
            if name not in rows:
                rows[name] = {"from": where, "builtin": s["builtin"], "metrics": s["metrics"], "failures": s["failures"]}

    def iqm(name, m):
        v = rows[name]["metrics"][m]["iqm"]
        return math.inf if v is None else v

    names = list(rows)
    ranks = {m: {n: i + 1 for i, n in enumerate(sorted(names, key=lambda n: (iqm(n, m), names.index(n))))}
             for m in metrics}
    for n in names:
        rows[n]["ranks"] = {m: ranks[m][n] for m in metrics}
        rows[n]["mean_rank"] = sum(ranks[m][n] for m in metrics) / len(metrics)
    def failed(n):
        f = rows[n]["failures"]
        return f["failed"] / f["n"] if f["n"] else 1.0

    ordered = sorted(names, key=lambda n: (failed(n), ranks[rank_by][n], rows[n]["mean_rank"], n))
    return {"format": "fuzzy_foaic.leaderboard/1", "protocol": first["protocol"], "rank_by": rank_by,
            "metrics": metrics, "order": ordered, "strategies": rows}


def _table(board: dict) -> tuple[list[str], list[list[str]]]:
    header = ["rank", "strategy", "kind", *[f"{m} IQM [95 % CI]" for m in board["metrics"]], "failed", "mean rank",
              "scorecard"]
    rows = []
    for i, n in enumerate(board["order"]):
        r = board["strategies"][n]
        f = r["failures"]
        rows.append([str(i + 1), n, "built-in" if r["builtin"] else "evaluated",
                     *[iqm_cell(r["metrics"][m]) for m in board["metrics"]],
                     f"{f['failed']}/{f['n']}", f"{r['mean_rank']:.2f}", r["from"]])
    return header, rows


def write_leaderboard(out_dir: Path, board: dict) -> list[Path]:
    header, rows = _table(board)
    note = (f"Ranked by the fraction of failed test runs, then by the interquartile mean of {board['rank_by']} "
            f"(lower is better), then by the mean rank over {', '.join(board['metrics'])}.")
    title = f"Leaderboard: protocol {short(board['protocol'])}"
    md = [f"# {title}\n", note + "\n", "| " + " | ".join(header) + " |", "|" + "---|" * len(header),
          *["| " + " | ".join(r) + " |" for r in rows]]
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        paths = [out_dir / "leaderboard.md", out_dir / "leaderboard.html", out_dir / "leaderboard.json"]
        write_atomic(paths[0], "\n".join(md) + "\n")
        write_atomic(paths[1], page(title, [note], [("Ranking", "", header, rows)], {}))
        write_atomic(paths[2], json.dumps(board, indent=2, allow_nan=False) + "\n")
    except OSError as exc:
        raise OutputError(f"--out {out_dir}: cannot write there ({exc.strerror or exc})") from None
    return paths
