"""``fuzzy-foaic leaderboard``: scorecards of one protocol merged into one ranked table
(``leaderboard.md``, ``leaderboard.html``, ``leaderboard.json``); scorecards of different
protocols (another hash: another protocol file or code) are refused."""

from __future__ import annotations

import json
from pathlib import Path

from ..bench.results import OutputError, write_atomic
from ..scenario import ScenarioError
from .protocol import short
from .render import failures_cell, iqm_cell, page
from .scorecard import FORMAT, all_failed, ranks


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


def _source(s: dict) -> str:
    """A controller's source in one phrase: ``distribution version`` or ``file (sha256 0123456789ab)``."""
    src = s.get("strategy_source") or {}
    if src.get("distribution"):
        return f"{src['distribution']} {src.get('version')}"
    if src.get("file"):
        return f"{src['file']} (sha256 {str(src.get('sha256'))[:12]})"
    return json.dumps(src, sort_keys=True)


def merge(cards: list[tuple[str, dict]]) -> dict:
    """One ranked table from scorecards of the same protocol hash: fewer failed test runs first,
    then the better rank on ``rank_by``, then the lower mean rank over the metrics. A name that two
    scorecards give to controllers of different sources (``strategy_source``) is refused; the
    ranks (:func:`~fuzzy_foaic.evaluate.scorecard.ranks`, ties shared) do not depend on the order
    of ``cards``."""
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
            if name in rows:
                if rows[name]["strategy_source"] != s.get("strategy_source"):
                    raise ScenarioError(
                        f"leaderboard: {name!r} names two different controllers: {_source(rows[name])} in "
                        f"{rows[name]['from']} and {_source(s)} in {where}; rename one of them"
                    )
                continue
            rows[name] = {"from": where, "builtin": s["builtin"], "strategy_source": s.get("strategy_source"),
                          "metrics": s["metrics"], "failures": s["failures"],
                          "parts": {p: {"metrics": {rank_by: sec["strategies"][name]["metrics"][rank_by]},
                                        "failures": sec["strategies"][name]["failures"]}
                                    for p, sec in card.get("parts", {}).items()}}
    names = sorted(rows)
    rank = {m: ranks({n: (all_failed(rows[n]["failures"]), rows[n]["metrics"][m]["iqm"]) for n in names})
            for m in metrics}
    for n in names:
        rows[n]["ranks"] = {m: rank[m][n] for m in metrics}
        ranked = [rank[m][n] for m in metrics if rank[m][n] is not None]
        rows[n]["mean_rank"] = sum(ranked) / len(ranked) if ranked else None

    def failed(n):
        f = rows[n]["failures"]
        return f["failed"] / f["n"] if f["n"] else 1.0

    ordered = sorted(names, key=lambda n: (failed(n), rank[rank_by][n] or 0, rows[n]["mean_rank"] or 0, n))
    return {"format": "fuzzy_foaic.leaderboard/2", "protocol": first["protocol"], "rank_by": rank_by,
            "metrics": metrics, "parts": list(first.get("parts", {})), "order": ordered,
            "strategies": {n: rows[n] for n in names}}


def _table(board: dict) -> tuple[list[str], list[list[str]]]:
    parts = board.get("parts", [])
    header = ["rank", "strategy", "kind", *[f"{m} IQM [95 % CI]" for m in board["metrics"]], "failed",
              *[f"{p}: {board['rank_by']} IQM, failed" for p in parts], "mean rank", "scorecard"]
    rows = []
    for i, n in enumerate(board["order"]):
        r = board["strategies"][n]
        f = r["failures"]
        rows.append([str(i + 1), n, "built-in" if r["builtin"] else "evaluated",
                     *[iqm_cell(r["metrics"][m]) for m in board["metrics"]],
                     failures_cell(f),
                     *[f"{iqm_cell(r['parts'][p]['metrics'][board['rank_by']])}; {failures_cell(r['parts'][p]['failures'])}"
                       for p in parts],
                     "-" if r["mean_rank"] is None else f"{r['mean_rank']:.2f}", r["from"]])
    return header, rows


def write_leaderboard(out_dir: Path, board: dict) -> list[Path]:
    header, rows = _table(board)
    note = (f"Ranked by the fraction of failed test runs, then by the interquartile mean of {board['rank_by']} "
            f"(lower is better), then by the mean rank over {', '.join(board['metrics'])} (ties share a rank; a "
            "strategy whose test runs all failed ranks last on every metric; a metric without values ranks nobody).")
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
