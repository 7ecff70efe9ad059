"""``compare`` end to end: read the tables, compute the statistics, write CSVs, PNGs and report.md.

    build_report(Path("human.csv"), [Path("full.csv"), Path("guess.csv")], Path("out"), levels_dirs=[Path("levels")])

The output folder holds ``levels.csv`` (per level and variant), ``summary.csv`` (the ablation
table with 95 % intervals), ``cumulative.csv``, one scatter PNG per variant, ``cumulative.png``,
heat maps for the chosen levels and ``report.md`` tying them together.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analysis.attempts import (
    MAX_ATTEMPTS,
    HumanAttempt,
    ModelAttempt,
    TableError,
    read_human,
    read_model,
    split_variants,
)
from analysis.compare import plots
from analysis.compare.outcomes import (
    Outcomes,
    first_actions,
    human_first_and_solving,
    human_outcomes,
    model_outcomes,
    solving_actions,
)
from analysis.compare.stats import (
    ABLATION_COLUMNS,
    Comparison,
    Difference,
    Estimate,
    ablation_rows,
    auccess,
    compare,
    compare_difference,
    mean_curve,
)
from analysis.model.variants import VARIANTS
from game.level import Level, load_levels

DEFAULT_HEATMAPS = 4
# quoted from the model reference (ssr-model.md §1), to read the table above against
PUBLISHED = (
    "Human 4.48",
    "Full 4.88 / 2.17 / 0.75",
    "P+S 4.86 / 2.35 / 0.59",
    "P+M 6.46 / 2.74 / 0.65",
    "S+M 5.83 / 2.81 / 0.70",
    "Prior 8.2 / 4.6 / 0.60",
    "Guess 8.85 / 4.87 / 0.67",
)


@dataclass
class Report:
    """What was written, for the caller (and the tests) to find."""

    out: Path
    comparisons: list[Comparison]
    differences: list[Difference] = field(default_factory=list)  # every other variant against the first
    files: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def label(variant: str) -> str:
    """The paper's name of a model variant (``ps`` -> ``P+S``); other names unchanged."""
    v = VARIANTS.get(variant)
    return v.label if v is not None else variant


def slug(name: str) -> str:
    """A file-name-safe form of a variant or level name."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "model"


def load_models(paths: list[Path]) -> dict[str, list[ModelAttempt]]:
    """Model rows by variant name over all files; a name used by two files gets the file name added."""
    out: dict[str, list[ModelAttempt]] = {}
    for path in paths:
        for name, rows in split_variants(path, read_model(path)).items():
            key = name if name not in out else f"{name} ({Path(path).stem})"
            if key in out:
                raise TableError(f"{path}: variant {name!r} appears twice; give the files different names")
            out[key] = rows
    return out


def _est_cells(name: str, e: object) -> dict[str, object]:
    if isinstance(e, Estimate):
        return {name: e.value, f"{name}_low": e.low, f"{name}_high": e.high}
    return {name: e if e is not None else ""}


def _write_csv(path: Path, rows: list[dict[str, object]]) -> Path:
    columns: list[str] = []
    for r in rows:
        columns.extend(c for c in r if c not in columns)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=columns, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return path


def _level_rows(
    human: dict[str, Outcomes], models: dict[str, dict[str, Outcomes]], comparisons: list[Comparison]
) -> list[dict[str, object]]:
    """Per level and variant: both sides' values, with 95 % bootstrap intervals on shared levels."""
    cis = {c.variant: c for c in comparisons}
    rows: list[dict[str, object]] = []
    for variant, groups in models.items():
        c = cis.get(variant)
        for lv in sorted(set(human) | set(groups)):
            h, m = human.get(lv), groups.get(lv)
            row: dict[str, object] = {
                "level": lv,
                "variant": variant,
                "participants": len(h) if h else 0,
                "human_attempts": h.mean_attempts if h else "",
                "human_accuracy": h.accuracy if h else "",
                "human_accuracy10": h.accuracy_within if h else "",
                "human_accuracy_reported": h.accuracy_reported if h else "",
                "human_auccess": auccess(h) if h else "",
                "runs": len(m) if m else 0,
                "model_attempts": m.mean_attempts if m else "",
                "model_accuracy": m.accuracy if m else "",
                "model_auccess": auccess(m) if m else "",
            }
            if c is not None and lv in c.levels:
                j = c.levels.index(lv)
                for side, ci in (("human", c.human_level_ci), ("model", c.model_level_ci)):
                    for measure in ("attempts", "accuracy"):
                        if measure in ci:
                            row[f"{side}_{measure}_low"] = float(ci[measure][0][j])
                            row[f"{side}_{measure}_high"] = float(ci[measure][1][j])
            rows.append(row)
    return rows


def differences(
    human: dict[str, Outcomes], models: dict[str, dict[str, Outcomes]], *, reps: int, seed: int
) -> list[Difference]:
    """Every variant after the first against the first (``compare_difference``: paired on people)."""
    names = list(models)
    return [
        compare_difference(human, models[names[0]], models[n], (names[0], n), reps=reps, seed=seed) for n in names[1:]
    ]


DIFFERENCE_MEASURES = (
    ("rmse", "attempts"), ("r", "attempts"), ("r", "accuracy"), ("r", "accuracy10"), ("r", "accuracy_reported"),
)


def difference_rows(diffs: list[Difference]) -> list[dict[str, object]]:
    """One row per difference: each statistic's difference (value/low/high), other minus base."""
    rows: list[dict[str, object]] = []
    for d in diffs:
        row: dict[str, object] = {"base": label(d.base), "variant": label(d.other), "levels": len(d.levels)}
        for stat, measure in DIFFERENCE_MEASURES:
            row.update(_est_cells(f"{stat}_{measure}", getattr(d, stat).get(measure)))
        rows.append(row)
    return rows


def difference_table(diffs: Sequence[Difference], header: list[str] | None = None) -> list[str]:
    """The markdown table of ``difference_rows`` (``header``: the column names, the model's first)."""
    header = header or [
        "variant", "levels", "RMSE placements", "r placements", "r accuracy", "r solved within 10", "r SuccessTrial",
    ]
    body = [
        [label(d.other), str(len(d.levels))] + [_fmt(getattr(d, stat).get(measure)) for stat, measure in DIFFERENCE_MEASURES]
        for d in diffs
    ]
    return md_table(header, body)


def md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def _fmt(v: object) -> str:
    if isinstance(v, Estimate):
        return v.fmt()
    if isinstance(v, float):
        return "n/a" if not np.isfinite(v) else f"{v:.2f}"
    return "" if v is None else str(v)


def build_report(
    human_path: Path,
    model_paths: list[Path],
    out: Path,
    *,
    levels_dirs: list[Path] | None = None,
    heatmap_levels: list[str] | None = None,
    reps: int = 1000,
    seed: int = 0,
    pictures: bool = True,
    kinds: list[str] | None = None,
) -> Report:
    """Compare every model variant in ``model_paths`` with the people in ``human_path``; write into ``out``.

    levels_dirs: folders of level files (vtlab or original format) to draw the scenes under heat maps.
    heatmap_levels: levels to draw heat maps for (default: the first few levels both sides played).
    pictures: False writes the tables and report.md only (much faster).
    kinds: keep only vtlab sessions of these kinds (``live``, ``test``, ``pilot``); None keeps all.
    """
    table_notes: list[str] = []
    human_rows = read_human(human_path, kinds=kinds, notes=table_notes)
    model_rows = load_models(model_paths)
    human = human_outcomes(human_rows)
    models = {v: model_outcomes(rows) for v, rows in model_rows.items()}
    out.mkdir(parents=True, exist_ok=True)
    report = Report(out, [compare(human, groups, v, reps=reps, seed=seed) for v, groups in models.items()])
    report.differences = differences(human, models, reps=reps, seed=seed)
    report.notes.extend(table_notes)
    for c in report.comparisons:
        only_model = sorted(set(models[c.variant]) - set(human))
        if only_model:
            report.notes.append(f"{c.variant}: levels without human data, left out: {', '.join(only_model)}")
        if len(c.levels) < 2:
            report.notes.append(f"{c.variant}: {len(c.levels)} level(s) in common with people; r is undefined")
    all_levels = sorted(set().union(*[set(c.levels) for c in report.comparisons])) if report.comparisons else []
    only_human = sorted(set(human) - set(all_levels))
    if only_human:
        report.notes.append(f"levels without model data: {', '.join(only_human)}")

    files = report.files
    files.append(_write_csv(out / "levels.csv", _level_rows(human, models, report.comparisons)))
    summary = []
    for row in ablation_rows(report.comparisons):
        cells: dict[str, object] = {"label": label(str(row["variant"]))}
        for k, v in row.items():
            cells.update(_est_cells(k, v))
        summary.append(cells)
    files.append(_write_csv(out / "summary.csv", summary))
    if report.differences:
        files.append(_write_csv(out / "differences.csv", difference_rows(report.differences)))
    curve_rows: list[dict[str, object]] = []
    curves = {"Human": (human, all_levels), **{v: (g, [lv for lv in all_levels if lv in g]) for v, g in models.items()}}
    for name, (groups, lvs) in curves.items():
        for step, share in enumerate(mean_curve(groups, lvs), start=1):
            curve_rows.append({"group": name, "k": step, "share_solved": float(share), "levels": len(lvs)})
    files.append(_write_csv(out / "cumulative.csv", curve_rows))

    if pictures:
        for c in report.comparisons:
            if c.levels:
                files.append(plots.scatter(c, out / f"scatter_{slug(c.variant)}.png"))
        files.append(plots.cumulative(human, models, all_levels, out / "cumulative.png"))
        files.extend(_heatmaps(report, human_rows, model_rows, all_levels, levels_dirs, heatmap_levels))
    files.append(_markdown(report, human_path, model_paths, reps, seed))
    return report


def _heatmaps(
    report: Report,
    human_rows: list[HumanAttempt],
    model_rows: dict[str, list[ModelAttempt]],
    all_levels: list[str],
    levels_dirs: list[Path] | None,
    chosen: list[str] | None,
) -> list[Path]:
    scenes: dict[str, Level] = {}
    if levels_dirs:
        problems: list[str] = []
        scenes = load_levels(*levels_dirs, problems=problems)
        report.notes.extend(f"level files: {p}" for p in problems)
    if chosen is None:
        wanted = all_levels[:DEFAULT_HEATMAPS]
    else:  # "all" stands for every level either side played
        wanted = list(dict.fromkeys(lv for c in chosen for lv in (all_levels if c == "all" else [c])))
    h_first, h_solving = human_first_and_solving(human_rows)
    paths: list[Path] = []
    for lv in wanted:
        if levels_dirs and lv not in scenes:
            report.notes.append(f"heat map of {lv}: no level {lv!r} in the level folders; drawn without the scene")
        for variant, rows in model_rows.items():
            level_rows = [r for r in rows if r.Trial == lv]
            if not level_rows and lv not in h_first:
                continue
            path = report.out / f"heatmap_{slug(lv)}_{slug(variant)}.png"
            paths.append(
                plots.heatmap(
                    lv,
                    variant,
                    scenes.get(lv),
                    first_actions(level_rows).get(lv, []),
                    solving_actions(level_rows).get(lv, []),
                    h_first.get(lv, []),
                    h_solving.get(lv, []),
                    path,
                )
            )
    return paths


def _markdown(report: Report, human_path: Path, model_paths: list[Path], reps: int, seed: int) -> Path:
    lines = [
        "# Model-human comparison",
        "",
        f"People: `{human_path}`. Models: {', '.join(f'`{p}`' for p in model_paths)}.",
        f"Intervals: 95 % bootstrap, participants and model runs resampled within each level, "
        f"{reps} repetitions, seed {seed}. Model attempts = min(TotalAttempts, {MAX_ATTEMPTS}); human "
        "attempts = placements up to and including the first success (all if never solved).",
        "",
    ]
    if report.notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in report.notes] + [""]
    rows = ablation_rows(report.comparisons)
    lines += ["## Ablation table", ""]
    header = [
        "variant",
        "levels",
        "placements",
        "RMSE placements",
        "r placements",
        "r accuracy",
        "RMSE accuracy",
        "r solved within 10",
        "r SuccessTrial",
        "AUCCESS",
    ]
    keys = ABLATION_COLUMNS  # the same columns, in the same order, as the ablation CSV
    body = [[label(str(r["variant"]))] + [_fmt(r.get(k)) for k in keys[1:]] for r in rows]
    lines += md_table(header, body) + [""]
    if report.differences:
        base = label(report.differences[0].base)
        lines += [
            f"### Against {base}",
            "",
            f"Each variant's statistic minus {base}'s (a negative RMSE, a positive r favours the variant), with a "
            "paired 95 % interval: each repetition resamples the participants once and compares both models with "
            "that one resample, so an interval that excludes 0 means these people and runs tell the two apart, "
            "even where the two intervals above overlap.",
            "",
        ]
        lines += difference_table(report.differences) + [""]
    tables = ["summary.csv", "levels.csv", "cumulative.csv"] + (["differences.csv"] if report.differences else [])
    lines += ["Tables: " + ", ".join(f"[{t}]({t})" for t in tables) + ".", ""]
    lines += [
        "For orientation, the published results (Allen, Smith & Tenenbaum, workshop version, 20 levels; "
        "placements / RMSE of placements / accuracy r): " + "; ".join(PUBLISHED) + ".",
        "",
    ]
    lines += ["## Per level", ""]
    for c in report.comparisons:
        lines += [f"### {c.variant}", ""]
        body = [
            [
                lv,
                f"{c.human['attempts'][i]:.2f}",
                f"{c.model['attempts'][i]:.2f}",
                f"{c.human['accuracy'][i]:.2f}",
                f"{c.human['accuracy10'][i]:.2f}",
                f"{c.human['accuracy_reported'][i]:.2f}",
                f"{c.model['accuracy'][i]:.2f}",
            ]
            for i, lv in enumerate(c.levels)
        ]
        lines += md_table(
            [
                "level",
                "people placements",
                "model placements",
                "people accuracy",
                "people solved within 10",
                "people SuccessTrial",
                "model accuracy",
            ],
            body,
        ) + [""]
    lines += ["## Pictures", ""]
    for p in report.files:
        if p.suffix == ".png":
            lines += [f"![{p.stem}]({p.name})", ""]
    path = report.out / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
