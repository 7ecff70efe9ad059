"""docs/model.md's generator: the tables come from the runs it made, the pictures exist, repeats count right."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from analysis.attempts import TableError, read_model
from analysis.compare.model_doc import check_replayed, reused_runs, runs_file
from analysis.compare.repeats import repeat_counts, repeat_rate
from analysis.model.params import DEFAULT_PARAMS
from analysis.model.records import write_records
from analysis.model.runner import run_many
from game.level import parse_level
from tests.analysis import compare_data as data
from vtlab.cli import main as vtlab_main


def test_repeat_counts_follow_the_definition() -> None:
    runs = [
        [("obj1", 100.0, 100.0, False), ("obj1", 105.0, 104.0, False), ("obj2", 100.0, 100.0, False)],
        # within 10 units but the earlier one solved: not a repeat of a failure (and the run ends there anyway)
        [("obj1", 0.0, 0.0, False), ("obj1", 300.0, 300.0, False), ("obj1", 9.0, 0.0, True)],
    ]
    # run 1: the second placement repeats the first (same tool, 6.4 units); the third has another tool
    # run 2: the third is 9 units from the first failure
    assert repeat_counts(runs) == (2, 4)
    assert repeat_rate(runs, radius=5.0) == 0.0
    assert np.isnan(repeat_rate([[("obj1", 1.0, 1.0, True)]]))


@pytest.mark.slow
def test_report_writes_tables_and_pictures_from_its_own_runs(tmp_path: Path) -> None:
    levels = tmp_path / "levels"
    levels.mkdir()
    (levels / "Shelf.json").write_text(json.dumps(data.ball_level("Shelf")), encoding="utf-8")
    placements = [  # p1 solves on the second try; p2 repeats a failure
        ("p1", 0, "obj1", 300.0, 500.0, True, False),
        ("p1", 1, "obj1", 290.0, 480.0, True, True),
        ("p2", 0, "obj2", 200.0, 300.0, False, False),
        ("p2", 1, "obj2", 202.0, 301.0, False, False),
    ]
    rows: list[dict[str, object]] = [
        dict(ID=i, Trial="Shelf", AttemptNum=k, Tool=t, PosX=x, PosY=y, Time=0, SuccessTrial=st, TrialOrder=0, SuccessPlace=sp)
        for i, k, t, x, y, st, sp in placements
    ]
    human = data.write_csv(tmp_path / "people.csv", rows, data.HUMAN_HEADER)
    out = tmp_path / "docs" / "model.md"
    argv = ["model", "report", "--human", str(human), "--levels", str(levels), "--runs", "3", "--reps", "20"]
    argv += ["--variant", "full", "--variant", "guess", "--variant", "prior", "--out", str(out), "--work", str(tmp_path / "work")]
    published = tmp_path / "published"  # published runs of a level this report does not play: left out
    published.mkdir()
    other = [dict(Trial="Other", Idx=0, AttemptNum=0, TotalAttempts=1, Tool="obj1", PosX=1.0, PosY=1.0)]
    data.write_csv(published / "ssup_full.csv", other, data.MODEL_HEADER)
    argv += ["--published", str(published), "--no-progress"]
    assert vtlab_main(argv) == 0
    text = out.read_text()
    for heading in ("## Parameters", "## Ablations", "## First placements under the prior", "## Repeats", "## First tool"):
        assert heading in text
    # the runs it made are what the table reports
    guess = read_model(tmp_path / "work" / "guess.csv.gz")  # compressed, to be kept in the repository
    mean = np.mean([min(r.TotalAttempts, 10) for r in guess if r.AttemptNum == 0])
    ablations = text.split("## Ablations")[1].split("\n## ")[0].split("Targets for Full")[0]
    (row,) = [line for line in ablations.splitlines() if line.startswith("| Guess |")]
    assert row.split("|")[3].strip().startswith(f"{mean:.2f}")
    header = ablations.strip().splitlines()[0].split("|")
    assert header[6].strip() == "accuracy r" and header[7].strip() == "accuracy r, people within 10"
    assert len(row.split("|")) == len(header)
    assert "| people | 50.0 % | 1 / 2 |" in text
    # Guess and Prior against Full, paired on the people: the RMSE difference is that of the two rows
    against = text.split("### Full against the others")[1].split("\n### ")[0]
    rmse = {
        name: float(next(r for r in ablations.splitlines() if r.startswith(f"| {name} |")).split("|")[4].split()[0])
        for name in ("Full", "Guess")
    }
    (row,) = [line for line in against.splitlines() if line.startswith("| Guess |")]
    assert float(row.split("|")[3].split()[0]) == pytest.approx(rmse["Guess"] - rmse["Full"], abs=0.011)
    assert "lowest RMSE of vtlab's variants" in text and "by the paired interval" in text
    assert "(of those in this report; not run: P+S, P+M, S+M, SSUP)" in text  # the claim says what it covers
    # first tools: people tie 1-1, so their favourite is obj1; no per-level column for models not run
    firsts = [r.Tool for r in guess if r.AttemptNum == 0]
    first_tool = text.split("## First tool")[1].split("\n## ")[0]
    assert "| Shelf | obj1 | 0.50 |" in first_tool and "| Guess |" in first_tool
    assert "| published SSUP" not in text  # its runs are of no level played here
    (row,) = [line for line in first_tool.splitlines() if line.startswith("| Guess |")]
    less = "1 of 1" if firsts.count("obj1") / len(firsts) < 0.5 else "0 of 1"
    assert row.split("|")[3].strip() == less
    # the engines it states are those of the shipped parameters (both the original engine)
    assert "the real attempts run the original engine (`ORIGINAL_ENGINE`); the imagined rollouts run the original" in text
    pictures = sorted(p.name for p in (tmp_path / "docs" / "model").iterdir())
    assert "cumulative.png" in pictures
    for name in pictures:
        assert f"(model/{name})" in text


def test_reused_runs_must_be_the_runs_the_report_would_make(tmp_path: Path) -> None:
    level = parse_level(data.ball_level("Shelf"), "Shelf")
    path = tmp_path / "guess.csv"
    write_records(path, run_many([level], "guess", DEFAULT_PARAMS, 3, seed=1))
    rows = reused_runs(path, "guess", ["Shelf"], runs=3, seed=1)
    assert {r.Idx for r in rows} == {0, 1, 2}
    with pytest.raises(TableError, match=r"3 runs of 'Shelf', not runs 0\.\.3 \(--runs 4\)"):
        reused_runs(path, "guess", ["Shelf"], runs=4, seed=1)  # 3 runs reused as 4
    with pytest.raises(TableError, match="was not made with --seed 2"):
        reused_runs(path, "guess", ["Shelf"], runs=3, seed=2)
    with pytest.raises(TableError, match="is of variant 'guess', not 'prior'"):
        reused_runs(path, "prior", ["Shelf"], runs=3, seed=1)
    published = tmp_path / "published.csv"  # the published layout: no seeds to check
    lines = path.read_text(encoding="utf-8").splitlines()
    published.write_text("\n".join(",".join(line.split(",")[:7]) for line in lines) + "\n", encoding="utf-8")
    with pytest.raises(TableError, match="run 0 on 'Shelf' has no seed"):
        reused_runs(published, "guess", ["Shelf"], runs=3, seed=1)


def test_the_runs_file_of_a_variant_is_the_compressed_one_else_an_older_csv(tmp_path: Path) -> None:
    level = parse_level(data.ball_level("Shelf"), "Shelf")
    assert runs_file(tmp_path, "guess") is None
    write_records(tmp_path / "guess.csv", run_many([level], "guess", DEFAULT_PARAMS, 2, seed=1))
    assert runs_file(tmp_path, "guess") == tmp_path / "guess.csv"  # a report from before compression
    write_records(tmp_path / "guess.csv.gz", run_many([level], "guess", DEFAULT_PARAMS, 3, seed=1))
    assert runs_file(tmp_path, "guess") == tmp_path / "guess.csv.gz"
    assert len(reused_runs(tmp_path / "guess.csv.gz", "guess", ["Shelf"], runs=3, seed=1)) >= 3
    assert runs_file(tmp_path, "prior") is None


def test_reused_runs_of_another_model_are_caught_by_a_replay(tmp_path: Path) -> None:
    # the right runs and seeds, but made with other parameters (as after a change of the shipped fit):
    # replaying run 0 of the level shows it, so the report refuses to describe them as today's model
    level = parse_level(data.ball_level("Shelf"), "Shelf")
    ours, other = tmp_path / "ours.csv", tmp_path / "other.csv"
    write_records(ours, run_many([level], "prior", DEFAULT_PARAMS, 3, seed=1))
    write_records(other, run_many([level], "prior", DEFAULT_PARAMS.with_(sigma_x=80.0), 3, seed=1))
    check_replayed(ours, "prior", reused_runs(ours, "prior", ["Shelf"], runs=3, seed=1), [level], seed=1)
    stale = reused_runs(other, "prior", ["Shelf"], runs=3, seed=1)  # passes the seed checks
    with pytest.raises(TableError, match=r"run 0 on 'Shelf' plays differently with this code and the shipped"):
        check_replayed(other, "prior", stale, [level], seed=1)


def test_report_names_a_bad_table_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    levels = tmp_path / "levels"
    levels.mkdir()
    (levels / "Shelf.json").write_text(json.dumps(data.ball_level("Shelf")), encoding="utf-8")
    bad = tmp_path / "people.csv"
    bad.write_text("a,b\n1,2\n", encoding="utf-8")
    argv = ["model", "report", "--human", str(bad), "--levels", str(levels), "--runs", "1", "--variant", "guess"]
    argv += ["--out", str(tmp_path / "model.md"), "--work", str(tmp_path / "work"), "--no-progress"]
    assert vtlab_main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("vtlab: error: ") and "missing column(s) ID, Trial" in err
    assert "Traceback" not in err and not (tmp_path / "model.md").exists()
