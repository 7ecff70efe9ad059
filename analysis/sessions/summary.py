"""Summaries of a session replay: per participant, per level, per attempt number, and which variant
explains each participant's sequence best (the highest total log-likelihood over the sessions that
every variant scored, so the totals add up the same placements).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from analysis.model.variants import get_variant
from analysis.sessions.session import AttemptScore

Row = dict[str, object]


def _group(
    scores: Sequence[AttemptScore], key: Callable[[AttemptScore], tuple[object, ...]], names: tuple[str, ...]
) -> list[Row]:
    groups: dict[tuple[object, ...], list[AttemptScore]] = {}
    for s in scores:
        groups.setdefault(key(s), []).append(s)
    rows: list[Row] = []
    for k, ss in sorted(groups.items(), key=lambda kv: tuple(str(x) for x in kv[0])):
        ll = np.array([s.log_lik for s in ss])
        pct = np.array([s.percentile for s in ss])
        rows.append(
            {
                **dict(zip(names, k, strict=True)),
                "sessions": len({(s.participant, s.level) for s in ss}),
                "attempts": len(ss),
                "total_log_lik": float(ll.sum()),
                "mean_log_lik": float(ll.mean()),
                # > 0: the model predicts these placements better than uniformly random play
                "mean_gain_over_uniform": float(ll.mean() - np.mean([s.uniform_log_lik for s in ss])),
                "mean_percentile": float(pct.mean()),
                "median_percentile": float(np.median(pct)),
            }
        )
    return rows


def by_participant(scores: Sequence[AttemptScore]) -> list[Row]:
    """One row per participant and variant."""
    return _group(scores, lambda s: (s.participant, s.variant), ("participant", "variant"))


def by_level(scores: Sequence[AttemptScore]) -> list[Row]:
    """One row per level and variant."""
    return _group(scores, lambda s: (s.level, s.variant), ("level", "variant"))


def by_attempt(scores: Sequence[AttemptScore]) -> list[Row]:
    """One row per variant and memory size: does the model predict later placements better?"""
    return _group(scores, lambda s: (s.variant, s.memory), ("variant", "memory"))


def best_variants(scores: Sequence[AttemptScore], variants: Sequence[str]) -> list[Row]:
    """Per participant: the variant with the highest total log-likelihood and its margin over the next.

    Only sessions scored under every variant count, so each total sums the same placements.
    """
    per: dict[str, dict[str, dict[str, float]]] = {}  # participant -> level -> variant -> total
    for s in scores:
        lv = per.setdefault(s.participant, {}).setdefault(s.level, {})
        lv[s.variant] = lv.get(s.variant, 0.0) + s.log_lik
    rows: list[Row] = []
    for pid, levels in sorted(per.items()):
        shared = [lv for lv, by_v in levels.items() if all(v in by_v for v in variants)]
        if not shared:
            continue
        totals = {v: sum(levels[lv][v] for lv in shared) for v in variants}
        ranked = sorted(totals.items(), key=lambda kv: -kv[1])
        margin = ranked[0][1] - ranked[1][1] if len(ranked) > 1 else float("nan")
        rows.append(
            {
                "participant": pid,
                "levels": len(shared),
                "best": ranked[0][0],
                "margin_log_lik": margin,
                **{f"log_lik_{v}": t for v, t in totals.items()},
            }
        )
    return rows


def best_counts(best: Sequence[Row], variants: Sequence[str]) -> dict[str, int]:
    """How many participants each variant explains best."""
    return {v: sum(1 for r in best if r["best"] == v) for v in variants}


def write_csv(path: Path, rows: Sequence[Row]) -> Path:
    """Rows as CSV (floats to 6 significant digits)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    columns: list[str] = []
    for r in rows:
        columns.extend(c for c in r if c not in columns)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow({k: f"{v:.6g}" if isinstance(v, float) else v for k, v in r.items()})
    return path


def attempt_rows(scores: Sequence[AttemptScore]) -> list[Row]:
    names = [f.name for f in fields(AttemptScore)]
    return [{n: asdict(s)[n] for n in names} for s in scores]


def format_summary(scores: Sequence[AttemptScore], variants: Sequence[str]) -> str:
    """A short text report for the terminal."""
    lines = [f"{'variant':<8} {'attempts':>8} {'mean log-lik':>13} {'vs uniform':>11} {'mean pct':>9}"]
    for v in variants:
        ss = [s for s in scores if s.variant == v]
        if ss:
            lines.append(
                f"{v:<8} {len(ss):>8} {np.mean([s.log_lik for s in ss]):>13.3f} "
                f"{np.mean([s.log_lik - s.uniform_log_lik for s in ss]):>+11.3f} "
                f"{np.mean([s.percentile for s in ss]):>9.1f}"
            )
    if len(variants) > 1:
        best = best_variants(scores, variants)
        counts = best_counts(best, variants)
        lines.append("participants best explained: " + ", ".join(f"{v} {n}" for v, n in counts.items()))
    return "\n".join(lines)


def _number(value: object) -> float:
    if not isinstance(value, (int, float)):
        raise TypeError(f"expected a number, got {value!r}")
    return float(value)


def participants_markdown(scores: Sequence[AttemptScore], variants: Sequence[str]) -> str:
    """The per-participant summary as a Markdown table (for docs/model.md): each participant's
    placements, total log-likelihood under each variant, the best variant and its margin over the
    next; then one line per variant with its total and how many participants it explains best.

    As in ``best_variants``, only sessions scored under every variant count.
    """
    labels = {v: get_variant(v).label for v in variants}
    best = best_variants(scores, variants)
    placements: dict[str, int] = {}
    first = variants[0]
    for s in scores:
        if s.variant == first:
            placements[s.participant] = placements.get(s.participant, 0) + 1
    head = ["participant", "placements", *(f"log-lik {labels[v]}" for v in variants), "best", "margin"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(" --- " for _ in head) + "|"]
    for r in best:
        pid = str(r["participant"])
        margin = r["margin_log_lik"]
        cells = [
            pid,
            str(placements.get(pid, 0)),
            *(f"{_number(r[f'log_lik_{v}']):.1f}" for v in variants),
            labels[str(r["best"])],
            "" if not isinstance(margin, float) or math.isnan(margin) else f"{margin:.1f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    counts = best_counts(best, variants)
    totals = {v: sum(_number(r[f"log_lik_{v}"]) for r in best) for v in variants}
    lines.append("")
    lines.append("| variant | total log-lik | participants best explained |")
    lines.append("| --- | --- | --- |")
    lines.extend(f"| {labels[v]} | {totals[v]:.1f} | {counts[v]} of {len(best)} |" for v in variants)
    return "\n".join(lines) + "\n"


def write_outputs(scores: Sequence[AttemptScore], variants: Sequence[str], out: Path) -> list[Path]:
    """attempts.csv, participants.csv, levels.csv, by_attempt.csv and best_variant.csv in ``out``."""
    paths = [
        write_csv(out / "attempts.csv", attempt_rows(scores)),
        write_csv(out / "participants.csv", by_participant(scores)),
        write_csv(out / "levels.csv", by_level(scores)),
        write_csv(out / "by_attempt.csv", by_attempt(scores)),
    ]
    if len(variants) > 1:
        paths.append(write_csv(out / "best_variant.csv", best_variants(scores, variants)))
    return paths
