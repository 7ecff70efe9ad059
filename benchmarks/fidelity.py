"""Fidelity to the original game: replay recorded human placements and count agreement per level.

    python benchmarks/fidelity.py --attempts FILE.csv --levels DIR [--levels DIR ...]
        [--workers N] [--engine NAME] [--variant NAME=JSON ...] [--markdown]

Each column is one engine configuration: ``original_engine`` (ORIGINAL_ENGINE, the default: the
original game with its engine's broad and narrow phase), ``chipmunk7_contacts`` (CHIPMUNK7_CONTACTS:
the original game's semantics on Chipmunk 7's contacts) and every ``--variant``, given as a name and
a JSON object of changes to CHIPMUNK7_CONTACTS, e.g.
``--variant 'chipmunk7_early={"late_static_contacts": false}'``. ``--engine NAME`` runs only that
preset (and the variants). The attempt file is in the published
layout (see analysis.replay); the human data are third-party and are not part of vtlab, so this
script is run by whoever has them.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from analysis.parallel import default_workers  # noqa: E402
from analysis.replay import Report, read_attempts, replay  # noqa: E402
from game.level import load_levels  # noqa: E402
from game.settings import CHIPMUNK7_CONTACTS, ORIGINAL_ENGINE, WorldSettings  # noqa: E402


def parse_variant(text: str) -> tuple[str, WorldSettings]:
    name, _, spec = text.partition("=")
    try:
        changes = json.loads(spec) if spec else {}
        return name, CHIPMUNK7_CONTACTS.with_(**changes)
    except (json.JSONDecodeError, TypeError, ValueError) as exc:
        raise SystemExit(f"--variant {text!r}: expected NAME={{json of WorldSettings changes}} ({exc})") from None


def table(reports: dict[str, Report], markdown: bool) -> str:
    levels = sorted({lv for r in reports.values() for lv in r.levels})
    cols = list(reports)
    sep = " | " if markdown else "  "

    def cell(r: Report, lv: str | None) -> str:
        t = r.total if lv is None else r.levels.get(lv)
        if t is None or not t.n:
            return "-"
        return f"{100 * (t.rate or 0):5.1f}% ({t.agree}/{t.n})"

    head = ["level", "n", "human successes"] + cols
    rows = []
    first = reports[cols[0]]
    for lv in levels + [None]:
        t = first.total if lv is None else first.levels[lv]
        rows.append([lv or "**total**" if markdown else lv or "TOTAL", str(t.n), str(t.recorded_success)]
                    + [cell(reports[c], lv) for c in cols])
    widths = [max(len(x[i]) for x in [head] + rows) for i in range(len(head))]
    lines = [sep.join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
    if markdown:
        lines = ["| " + lines[0] + " |", "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
        lines += ["| " + sep.join(c.ljust(w) for c, w in zip(r, widths, strict=True)) + " |" for r in rows]
    else:
        lines += [sep.join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--attempts", type=Path, required=True)
    ap.add_argument("--levels", type=Path, action="append", required=True)
    ap.add_argument("--workers", type=int, default=default_workers())
    ap.add_argument("--variant", action="append", default=[])
    ap.add_argument("--engine", choices=["original_engine", "chipmunk7_contacts"], default=None)
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    attempts, malformed = read_attempts(args.attempts)
    problems: list[str] = []
    levels = load_levels(*args.levels, problems=problems)
    for p in problems:
        print(f"skipped level: {p}", file=sys.stderr)
    presets = [("original_engine", ORIGINAL_ENGINE), ("chipmunk7_contacts", CHIPMUNK7_CONTACTS)]
    configs = [p for p in presets if args.engine in (None, p[0])] + [parse_variant(v) for v in args.variant]
    reports: dict[str, Report] = {}
    for name, settings in configs:
        t0 = time.perf_counter()
        reports[name] = replay(attempts, levels, workers=args.workers, settings=settings)
        print(f"{name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    print(table(reports, args.markdown))
    first = reports[next(iter(reports))]
    if first.unknown_levels:
        print(f"\nrows for levels not given (skipped): {sum(first.unknown_levels.values())} "
              f"({', '.join(sorted(first.unknown_levels))})")
    if malformed:
        print(f"malformed rows: {len(malformed)}")


if __name__ == "__main__":
    main()
