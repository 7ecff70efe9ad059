"""Many runs: seeds, the CSV records, and the same rows in-process, in a process pool and on Dask."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from analysis.attempts import TableError, read_model
from analysis.model.agent import ModelAttempt, run_model
from analysis.model.records import COLUMNS, ModelRecord, read_records, records_for_run, write_records
from analysis.model.runner import make_tasks, run_many, run_seed
from game.original import to_original
from tests.analysis.model_helpers import FAST, one_blas_thread, push_level, push_level_dict, write_levels
from vtlab.cli import main

SHORT = FAST.with_(max_attempts=2)
LEVELS = [push_level(block=False), push_level(ball_x=260.0, level_id="PushB")]


def _attempt(num: int, success: bool) -> ModelAttempt:
    return ModelAttempt(num, "box", 10.5 + num, 20.25, success, 1.0 if success else 0.125, None, 1, 0)


def test_run_seeds_are_stable_and_distinct() -> None:
    seeds = {run_seed(7, level, i) for level in ("Basic", "Catapult") for i in range(100)}
    assert len(seeds) == 200
    assert run_seed(7, "Basic", 3) == run_seed(7, "Basic", 3)
    assert run_seed(7, "Basic", 3) != run_seed(8, "Basic", 3)
    assert all(0 <= s < 2**63 for s in seeds)


def test_rows_replay_from_their_seed_column() -> None:
    rows = run_many(LEVELS[:1], "full", SHORT, runs=2, seed=5)
    for idx in (0, 1):
        mine = [r for r in rows if r.idx == idx]
        replay = run_model(LEVELS[0], "full", SHORT, np.random.default_rng(mine[0].seed))
        assert [(a.tool, a.x, a.y, a.success) for a in replay] == [(r.tool, r.pos_x, r.pos_y, r.success) for r in mine]


def test_total_attempts_is_eleven_for_an_unsolved_run() -> None:
    unsolved = records_for_run("L", 0, [_attempt(i, False) for i in range(10)], "guess", 1, 10)
    solved = records_for_run("L", 1, [_attempt(0, False), _attempt(1, True)], "guess", 2, 10)
    assert {r.total_attempts for r in unsolved} == {11}
    assert {r.total_attempts for r in solved} == {2}
    assert [r.attempt_num for r in solved] == [0, 1]


def test_csv_header_is_the_published_layout_then_vtlab_columns(tmp_path: Path) -> None:
    rows = records_for_run("L", 3, [_attempt(0, False), _attempt(1, True)], "full", 123456789012345678, 10)
    path = tmp_path / "m.csv"
    assert write_records(path, rows) == 2
    with open(path, newline="") as fh:
        header = next(csv.reader(fh))
    assert header == ["Trial", "Idx", "AttemptNum", "TotalAttempts", "Tool", "PosX", "PosY"] + [
        "variant",
        "seed",
        "success",
        "reward",
    ]
    assert tuple(header) == COLUMNS
    assert read_records(path) == rows  # floats and 63-bit seeds survive the round trip exactly


def test_a_gz_name_writes_and_reads_compressed_runs_byte_for_byte_reproducibly(tmp_path: Path) -> None:
    rows = records_for_run("L", 0, [_attempt(0, False), _attempt(1, True)], "full", 7, 10)
    first, second = tmp_path / "a" / "m.csv.gz", tmp_path / "b" / "m.csv.gz"
    first.parent.mkdir()
    second.parent.mkdir()
    assert write_records(first, rows) == write_records(second, rows) == 2
    assert first.read_bytes()[:2] == b"\x1f\x8b"  # gzip's magic number
    assert first.read_bytes() == second.read_bytes()  # no timestamp: equal rows, equal bytes
    assert read_records(first) == rows
    assert [(r.Trial, r.AttemptNum, r.Tool) for r in read_model(first)] == [("L", 0, "box"), ("L", 1, "box")]


def test_a_gz_name_on_a_plain_or_truncated_file_is_a_clear_table_error(tmp_path: Path) -> None:
    plain = tmp_path / "plain.csv.gz"
    plain.write_text(",".join(COLUMNS) + "\n", encoding="utf-8")
    with pytest.raises(TableError, match=r"plain\.csv\.gz: not a readable gzip file"):
        read_model(plain)
    rows = records_for_run("L", 0, [_attempt(i, False) for i in range(10)], "full", 7, 10)
    whole = tmp_path / "whole.csv.gz"
    write_records(whole, rows * 50)
    cut = tmp_path / "cut.csv.gz"
    cut.write_bytes(whole.read_bytes()[: len(whole.read_bytes()) // 2])
    with pytest.raises(TableError, match=r"cut\.csv\.gz: not a readable gzip file"):
        read_model(cut)


def test_a_published_model_file_without_vtlab_columns_is_read(tmp_path: Path) -> None:
    path = tmp_path / "published.csv"
    path.write_text(
        "Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY\n"
        "Basic,0,0,2,obj1,1.5,2.5\nBasic,0,1,2,obj2,3,4\nBasic,1,0,11,obj3,5,6\n",
        encoding="utf-8",
    )
    rows = read_records(path)
    assert [r.success for r in rows] == [False, True, False]
    assert rows[1] == ModelRecord("Basic", 0, 1, 2, "obj2", 3.0, 4.0, "", -1, True, rows[1].reward)


def test_a_bad_model_file_is_explained(tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    path.write_text("Trial,Idx,AttemptNum\nBasic,0,0\n", encoding="utf-8")
    with pytest.raises(ValueError, match="missing column"):
        read_records(path)
    path.write_text(",".join(COLUMNS) + "\nBasic,zero,0,2,obj1,1,2,full,1,True,0.5\n", encoding="utf-8")
    with pytest.raises(ValueError, match="line 2: column Idx: cannot read 'zero'"):
        read_records(path)
    plain = tmp_path / "runs.csv.gz"  # a .gz name on a file that is not gzip
    plain.write_text(",".join(COLUMNS) + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match="runs.csv.gz: not a readable gzip file"):
        read_records(plain)


def test_tasks_are_level_by_level_and_validated() -> None:
    tasks = make_tasks(LEVELS, "pm", SHORT, runs=3, base_seed=1)
    assert [(t.level.id, t.run_index) for t in tasks] == [(lv.id, i) for lv in LEVELS for i in range(3)]
    with pytest.raises(ValueError, match="runs must be at least 1"):
        make_tasks(LEVELS, "pm", SHORT, runs=0, base_seed=1)
    with pytest.raises(ValueError, match="unknown model variant"):
        make_tasks(LEVELS, "nope", SHORT, runs=1, base_seed=1)


@pytest.fixture(scope="module")
def pooled() -> tuple[list[ModelRecord], list[int]]:
    """Rows of a two-process pool run (shared by the pool and the Dask test) and its progress calls."""
    done: list[int] = []
    rows = run_many(LEVELS, "full", SHORT, runs=3, seed=9, workers=2, progress=done.append)
    return rows, done


@pytest.mark.slow
def test_process_pool_gives_the_same_rows_as_one_process(pooled: tuple[list[ModelRecord], list[int]]) -> None:
    serial = run_many(LEVELS, "full", SHORT, runs=3, seed=9)
    rows, done = pooled
    assert rows == serial
    assert sum(done) == 6
    runs_in_order = list(dict.fromkeys((r.trial, r.idx) for r in serial))
    assert runs_in_order == [(lv.id, i) for lv in LEVELS for i in range(3)]


@pytest.mark.slow
@pytest.mark.skipif(
    importlib.util.find_spec("distributed") is None,
    reason="dask is an optional extra: pip install 'vtlab[dask]' to run the Dask test",
)
def test_dask_local_cluster_gives_the_same_rows_as_the_process_pool(
    pooled: tuple[list[ModelRecord], list[int]],
) -> None:
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        done: list[int] = []
        dasked = run_many(
            LEVELS, "full", SHORT, runs=3, seed=9, scheduler=cluster.scheduler_address, progress=done.append
        )
    assert dasked == pooled[0]
    assert sum(done) == 6


def test_cli_model_run_writes_the_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    levels = write_levels(tmp_path / "levels", push_level_dict(block=False), push_level_dict(260.0, "PushB"))
    out = tmp_path / "guess.csv"
    args = ["model", "run", "--levels", str(levels), "--variant", "guess", "--runs", "4", "--seed", "3"]
    code = main([*args, "--out", str(out), "--param", "max_time=6", "--no-progress"])
    assert code == 0
    rows = read_records(out)
    assert {r.trial for r in rows} == {"PushBall", "PushB"}
    assert {(r.trial, r.idx) for r in rows} == {(t, i) for t in ("PushBall", "PushB") for i in range(4)}
    assert {r.variant for r in rows} == {"guess"}
    assert f"{out}:" in capsys.readouterr().out
    # the same seed gives the same file; --level selects
    again = tmp_path / "again.csv"
    assert main([*args, "--out", str(again), "--param", "max_time=6", "--no-progress", "--workers", "1"]) == 0
    assert again.read_text() == out.read_text()
    one = tmp_path / "one.csv"
    assert main([*args, "--out", str(one), "--level", "PushB", "--param", "max_time=6", "--no-progress"]) == 0
    assert {r.trial for r in read_records(one)} == {"PushB"}


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--level", "Nope"], "no level Nope in"),
        (["--param", "act_threshold"], "write NAME=VALUE"),
        (["--param", "sigma_z=3"], "unknown model parameter 'sigma_z'"),
        (["--param", "n_rollouts=0"], "n_rollouts must be an integer >= 1"),
        (["--runs", "0"], "--runs must be at least 1"),
    ],
)
def test_cli_model_run_errors_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    levels = write_levels(tmp_path / "levels", push_level_dict())
    args = ["model", "run", "--levels", str(levels), "--runs", "1", "--seed", "0", "--out", str(tmp_path / "x.csv")]
    assert main([*args, "--no-progress", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_cli_model_run_reads_original_format_levels_as_the_other_commands_do(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "original"
    folder.mkdir()
    (folder / "PushB.json").write_text(json.dumps(to_original(push_level(260.0, "PushB"))), encoding="utf-8")
    out = tmp_path / "guess.csv"
    args = ["model", "run", "--levels", str(folder), "--variant", "guess", "--runs", "2", "--seed", "1"]
    assert main([*args, "--out", str(out), "--param", "max_time=6", "--no-progress"]) == 0, capsys.readouterr().err
    assert {(r.trial, r.idx) for r in read_records(out)} == {("PushB", 0), ("PushB", 1)}


def test_cli_model_run_rejects_a_missing_levels_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["model", "run", "--levels", str(tmp_path / "none"), "--runs", "1", "--seed", "0"]
    assert main([*args, "--out", str(tmp_path / "x.csv")]) == 2
    assert "not a folder of level files" in capsys.readouterr().err


__all__ = ["one_blas_thread"]  # the module-wide fixture from model_helpers
