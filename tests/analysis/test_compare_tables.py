"""Reading the human and model attempt tables: both layouts, and clear errors for bad rows."""

from __future__ import annotations

from pathlib import Path

import pytest

from analysis.attempts import TableError, read_human, read_model, split_variants
from analysis.compare.outcomes import model_outcomes
from tests.analysis.compare_data import HUMAN_HEADER, MODEL_HEADER, human_rows, write_human, write_model


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_reads_published_human_layout(tmp_path: Path) -> None:
    rows = read_human(write_human(tmp_path / "h.csv"))
    assert len(rows) == len(human_rows())
    first = rows[0]
    assert (first.ID, first.Trial, first.AttemptNum, first.SuccessPlace) == ("p1", "A", 2, True)
    assert isinstance(first.PosX, float) and first.SuccessTrial is True


def test_reads_vtlab_export_with_extra_columns(tmp_path: Path) -> None:
    rows = read_human(write_human(tmp_path / "h.csv", extra=True))
    assert len(rows) == len(human_rows())


def test_booleans_and_integers_in_common_spellings(tmp_path: Path) -> None:
    text = (
        ",".join(HUMAN_HEADER)
        + "\n"
        + "\n".join(
            [
                "p,L,0.0,obj1,1.5,2,,FALSE,3.0,0",
                "p,L,1,obj2,1.5,2,100,true,,1",
            ]
        )
        + "\n\n"
    )
    rows = read_human(_write(tmp_path / "h.csv", text))
    assert [r.SuccessPlace for r in rows] == [False, True]
    assert rows[0].AttemptNum == 0 and rows[0].TrialOrder == 3 and rows[0].Time is None
    assert rows[1].TrialOrder is None


def test_bad_number_names_file_line_and_column(tmp_path: Path) -> None:
    text = ",".join(HUMAN_HEADER) + "\np,L,0,obj1,1,2,0,True,0,False\np,L,1,obj1,left,2,0,True,0,False\n"
    path = _write(tmp_path / "h.csv", text)
    with pytest.raises(TableError) as err:
        read_human(path)
    msg = str(err.value)
    assert f"{path}:3:" in msg and "PosX" in msg and "'left'" in msg


def test_missing_column_is_named(tmp_path: Path) -> None:
    header = [c for c in HUMAN_HEADER if c != "SuccessPlace"]
    path = _write(tmp_path / "h.csv", ",".join(header) + "\np,L,0,obj1,1,2,0,True,0\n")
    with pytest.raises(TableError, match=r"h\.csv:1: missing column\(s\) SuccessPlace"):
        read_human(path)


@pytest.mark.parametrize(
    ("row", "problem"),
    [
        ("p,L,-1,obj1,1,2,0,True,0,False", "AttemptNum"),
        ("p,L,0,obj1,1,nan,0,True,0,False", "PosY"),
        ("p,L,0,obj1,1,2,0,maybe,0,False", "SuccessTrial"),
        ("p,L,0.5,obj1,1,2,0,True,0,False", "AttemptNum"),
        (",L,0,obj1,1,2,0,True,0,False", "ID"),
        ("p,L,0,obj1,1,2", "missing"),
        ("p,L,0,obj1,1,2,0,True,0,False,extra", "unquoted comma"),
    ],
)
def test_malformed_human_rows(tmp_path: Path, row: str, problem: str) -> None:
    path = _write(tmp_path / "h.csv", ",".join(HUMAN_HEADER) + "\n" + row + "\n")
    with pytest.raises(TableError) as err:
        read_human(path)
    assert f"{path}:2:" in str(err.value) and problem in str(err.value)


def test_repeated_plays_and_duplicate_rows_keep_the_first(tmp_path: Path) -> None:
    text = (
        ",".join(HUMAN_HEADER)
        + "\n"
        + "\n".join(
            [
                "p,L,0,obj1,1,2,0,True,5,False",
                "p,L,1,obj1,1,2,0,True,5,True",
                "p,L,0,obj2,9,9,0,True,6,True",  # the same level again, later in the session
                "p,L,1,obj3,1,2,0,True,5,True",  # attempt 1 of the first play twice
                "q,L,0,obj1,1,2,0,True,2,True",
            ]
        )
        + "\n"
    )
    notes: list[str] = []
    rows = read_human(_write(tmp_path / "h.csv", text), notes=notes)
    assert [(r.ID, r.AttemptNum, r.Tool) for r in rows] == [("p", 0, "obj1"), ("p", 1, "obj1"), ("q", 0, "obj1")]
    assert any("1 participant-level pair(s) appear under two TrialOrders" in n for n in notes)
    assert any("1 row(s) repeat an attempt number" in n for n in notes)


def test_empty_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(TableError, match="empty"):
        read_human(_write(tmp_path / "e.csv", ""))
    with pytest.raises(TableError, match="no data rows"):
        read_human(_write(tmp_path / "h.csv", ",".join(HUMAN_HEADER) + "\n"))
    with pytest.raises(TableError, match="cannot read"):
        read_model(tmp_path / "nope.csv")


def test_reads_model_layout_and_vtlab_columns(tmp_path: Path) -> None:
    plain = read_model(write_model(tmp_path / "full.csv"))
    assert plain[0].variant is None and plain[0].TotalAttempts == 2
    assert list(split_variants(tmp_path / "full.csv", plain)) == ["full"]
    tagged = read_model(write_model(tmp_path / "runs.csv", variant="guess"))
    assert tagged[0].variant == "guess" and tagged[0].seed == 7
    assert list(split_variants(tmp_path / "runs.csv", tagged)) == ["guess"]


@pytest.mark.parametrize(
    ("rows", "problem"),
    [
        (["L,0,0,12,obj1,1,2"], "TotalAttempts"),
        (["L,0,0,0,obj1,1,2"], "TotalAttempts"),
        (["L,x,0,3,obj1,1,2"], "Idx"),
        (["L,0,0,3,obj1,1,2", "L,0,1,4,obj1,1,2"], "same total"),
        (["L,0,0,1,obj1,1,2", "L,0,1,1,obj1,1,2"], "at most 1"),
    ],
)
def test_malformed_model_rows(tmp_path: Path, rows: list[str], problem: str) -> None:
    path = _write(tmp_path / "m.csv", ",".join(MODEL_HEADER) + "\n" + "\n".join(rows) + "\n")
    with pytest.raises(TableError) as err:
        read_model(path)
    assert str(path) in str(err.value) and problem in str(err.value)


def test_many_errors_are_capped(tmp_path: Path) -> None:
    bad = "\n".join(f"p,L,{i},obj1,x,2,0,True,0,False" for i in range(50))
    with pytest.raises(TableError) as err:
        read_human(_write(tmp_path / "h.csv", ",".join(HUMAN_HEADER) + "\n" + bad + "\n"))
    assert "stopped after 20 problems" in str(err.value)
    assert len(str(err.value).splitlines()) == 21


def test_vtlab_practice_rows_are_left_out(tmp_path: Path) -> None:
    header = ",".join(HUMAN_HEADER) + ",practice,reward\n"
    text = header + "p,Practice,0,obj1,1,2,0,True,0,True,True,1\np,L,0,obj1,1,2,0,False,1,False,False,0.2\n"
    path = _write(tmp_path / "h.csv", text)
    assert [r.Trial for r in read_human(path)] == ["L"]
    assert [r.Trial for r in read_human(path, include_practice=True)] == ["Practice", "L"]


def test_success_column_decides_a_run_with_another_cap(tmp_path: Path) -> None:
    # a run capped at 5 attempts: unsolved runs carry TotalAttempts 6 and success False everywhere
    header = ",".join(MODEL_HEADER) + ",variant,seed,success,reward\n"
    rows = [f"L,0,{k},6,obj1,1,2,full,1,False,0.1" for k in range(5)] + ["L,1,0,1,obj1,1,2,full,1,True,1.0"]
    out = model_outcomes(read_model(_write(tmp_path / "m.csv", header + "\n".join(rows) + "\n")))["L"]
    assert out.attempts.tolist() == [5.0, 1.0] and out.solved.tolist() == [False, True]


def test_session_kind_filter(tmp_path: Path) -> None:
    header = ",".join(HUMAN_HEADER) + ",session_kind\n"
    text = header + "a,L,0,obj1,1,2,0,True,1,True,live\nb,L,0,obj1,1,2,0,True,1,True,test\n"
    path = _write(tmp_path / "h.csv", text)
    assert [r.ID for r in read_human(path, kinds={"live"})] == ["a"]
    assert [r.ID for r in read_human(path)] == ["a", "b"]
    with pytest.raises(TableError, match="no rows of session kind pilot"):
        read_human(path, kinds={"pilot"})
    with pytest.raises(TableError, match="no session_kind column"):
        read_human(write_human(tmp_path / "plain.csv"), kinds={"live"})


def test_reads_what_the_server_exports(tmp_path: Path) -> None:
    """Contract: the server's attempt record (its header and value formatting) is readable as is."""
    import csv

    from server.records import AttemptRecord, header

    def record(pid: str, level: str, num: int, solved: bool, practice: bool = False) -> list[object]:
        values = {name: "" for name in header(AttemptRecord)}
        values.update(
            ID=pid,
            Trial=level,
            AttemptNum=num,
            Tool="obj2",
            PosX=101.5,
            PosY=355.25,
            Time=2345.0,
            SuccessTrial=solved,
            TrialOrder=0 if practice else 1,
            SuccessPlace=solved,
            practice=practice,
            session_kind="live",
            success_time_s=None if not solved else 3.2,
            reward=0.4,
            server_elapsed_ms=2400,
            remaining_ms=50000,
            trial_index=1,
        )
        return ["" if v is None else v for v in values.values()]

    path = tmp_path / "export.csv"
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\r\n")  # the server writes RFC 4180 line ends
        w.writerow(header(AttemptRecord))
        w.writerows(
            [
                record("s1", "Practice", 0, True, practice=True),
                record("s1", "Basic", 0, False),
                record("s1", "Basic", 1, True),
            ]
        )
    rows = read_human(path, kinds={"live"})
    assert [(r.Trial, r.AttemptNum, r.SuccessPlace) for r in rows] == [("Basic", 0, False), ("Basic", 1, True)]
    assert rows[0].PosX == 101.5 and rows[0].Tool == "obj2"


def test_a_63_bit_run_seed_is_read_exactly(tmp_path: Path) -> None:
    seed = 2**62 + 1  # not representable as a float
    path = tmp_path / "m.csv"
    path.write_text(f"{','.join(MODEL_HEADER)},seed\nBasic,0,0,1,obj1,1.5,2.5,{seed}\n", encoding="utf-8")
    assert read_model(path)[0].seed == seed
