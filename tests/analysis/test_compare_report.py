"""``build_report`` and ``vtlab analysis compare``: the report folder, its tables and the CLI errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from analysis.compare.report import build_report
from tests.analysis import compare_data as data
from vtlab.cli import main


@pytest.fixture
def inputs(tmp_path: Path) -> tuple[Path, list[Path], Path]:
    levels = tmp_path / "levels"
    levels.mkdir()
    for lv in ("A", "B"):
        (levels / f"{lv}.json").write_text(json.dumps(data.ball_level(lv)), encoding="utf-8")
    human = data.write_human(tmp_path / "human.csv", extra=True)
    models = [data.write_model(tmp_path / "full.csv"), data.write_model(tmp_path / "runs.csv", variant="guess")]
    return human, models, levels


def _read(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_report_folder_holds_pictures_and_tables(tmp_path: Path, inputs: tuple[Path, list[Path], Path]) -> None:
    human, models, levels = inputs
    out = tmp_path / "out"
    report = build_report(human, models, out, levels_dirs=[levels], heatmap_levels=["A", "C"], reps=30, seed=3)
    names = {p.name for p in out.iterdir()}
    assert {
        "report.md",
        "levels.csv",
        "summary.csv",
        "cumulative.csv",
        "cumulative.png",
        "scatter_full.png",
        "scatter_guess.png",
        "heatmap_A_full.png",
        "heatmap_C_guess.png",
    } <= names
    for p in report.files:
        assert p.exists() and p.stat().st_size > 0
        if p.suffix == ".png":
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = _read(out / "summary.csv")
    assert [r["variant"] for r in summary] == ["Human", "full", "guess"]
    assert [r["label"] for r in summary] == ["Human", "Full", "Guess"]
    full = summary[1]
    assert float(full["mean_attempts"]) == pytest.approx(sum(float(v) for v in data.MODEL_ATTEMPTS.values()) / 3)
    assert float(full["rmse_attempts_low"]) <= float(full["rmse_attempts"]) <= float(full["rmse_attempts_high"])
    per_level = _read(out / "levels.csv")
    row = next(r for r in per_level if r["level"] == "B" and r["variant"] == "full")
    assert float(row["human_attempts"]) == pytest.approx(16 / 3) and row["runs"] == "2"
    assert float(row["human_attempts_low"]) <= 16 / 3 <= float(row["human_attempts_high"])
    assert float(row["model_accuracy_low"]) == float(row["model_accuracy_high"]) == 1.0  # every run on B solved
    curve = [r for r in _read(out / "cumulative.csv") if r["group"] == "Human"]
    assert [int(r["k"]) for r in curve] == list(range(1, 11))
    text = (out / "report.md").read_text(encoding="utf-8")
    assert "![scatter_full](scatter_full.png)" in text and "| Human |" in text and "| Full |" in text
    # Guess against Full, paired on people: the point is the difference of the two rows of summary.csv
    (diff,) = _read(out / "differences.csv")
    assert (diff["base"], diff["variant"], diff["levels"]) == ("Full", "Guess", "3")
    guess = summary[2]
    for stat in ("rmse_attempts", "r_attempts"):
        assert float(diff[stat]) == pytest.approx(float(guess[stat]) - float(full[stat]), abs=1e-5)
        assert float(diff[f"{stat}_low"]) <= float(diff[stat]) <= float(diff[f"{stat}_high"])
    assert "### Against Full" in text and "[differences.csv](differences.csv)" in text
    assert [d.other for d in report.differences] == ["guess"]
    # C has no level file: the heat map is drawn without a scene, and the report says so
    assert any("C" in n and "without the scene" in n for n in report.notes)


def test_same_seed_same_summary(tmp_path: Path, inputs: tuple[Path, list[Path], Path]) -> None:
    human, models, _ = inputs
    a = build_report(human, models, tmp_path / "a", reps=40, seed=5, pictures=False)
    b = build_report(human, models, tmp_path / "b", reps=40, seed=5, pictures=False)
    assert not list((tmp_path / "a").glob("*.png"))
    assert (tmp_path / "a" / "summary.csv").read_text() == (tmp_path / "b" / "summary.csv").read_text()
    for m in ("attempts", "accuracy"):
        assert a.comparisons[0].r[m] == b.comparisons[0].r[m]
        assert a.comparisons[0].rmse[m] == b.comparisons[0].rmse[m]


def test_cli_compare(tmp_path: Path, inputs: tuple[Path, list[Path], Path], capsys: pytest.CaptureFixture[str]) -> None:
    human, models, levels = inputs
    out = tmp_path / "cli"
    argv = [
        "analysis",
        "compare",
        "--human",
        str(human),
        "--out",
        str(out),
        "--reps",
        "20",
        "--levels",
        str(levels),
        "--no-pictures",
    ]
    for m in models:
        argv += ["--model", str(m)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "full:" in printed and "report:" in printed
    assert (out / "report.md").exists() and (out / "summary.csv").exists() and not list(out.glob("*.png"))


def test_cli_reports_bad_rows_without_traceback(
    tmp_path: Path, inputs: tuple[Path, list[Path], Path], capsys: pytest.CaptureFixture[str]
) -> None:
    _, models, _ = inputs
    bad = tmp_path / "bad.csv"
    bad.write_text(",".join(data.HUMAN_HEADER) + "\np,A,0,obj1,1,2,0,yes,0,nope\n", encoding="utf-8")
    code = main(["analysis", "compare", "--human", str(bad), "--model", str(models[0]), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and f"{bad}:2: SuccessPlace" in err and "Traceback" not in err
    code = main(
        [
            "analysis",
            "compare",
            "--human",
            str(tmp_path / "missing.csv"),
            "--model",
            str(models[0]),
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert code == 2 and "no such file" in capsys.readouterr().err


def test_no_shared_levels_is_reported_not_a_crash(tmp_path: Path) -> None:
    human = data.write_human(tmp_path / "human.csv")
    rows = [{**r, "Trial": "X"} for r in data.model_rows() if r["Trial"] == "A"]
    model = data.write_csv(tmp_path / "other.csv", rows)
    report = build_report(human, [model], tmp_path / "out", reps=10, heatmap_levels=[])
    assert any("levels without human data" in n and "X" in n for n in report.notes)
    assert any("r is undefined" in n for n in report.notes)
    assert (tmp_path / "out" / "cumulative.png").exists() and (tmp_path / "out" / "report.md").exists()
