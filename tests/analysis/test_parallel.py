"""``analysis.parallel``: the one pool of worker processes (local spawn-based pool or Dask)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from analysis import parallel
from analysis.parallel import run_tasks

REPO = Path(__file__).resolve().parents[2]


def _square_after(task: tuple[int, float]) -> int:
    n, delay = task
    time.sleep(delay)
    return n * n


_SET_IN_THE_PARENT: list[int] = []  # a forked worker would inherit what the parent put here; a spawned one not


def _worker_facts(_: int) -> tuple[bool, str | None, int]:
    """Whether the worker inherited the parent's memory, its BLAS thread setting and its pid."""
    from threadpoolctl import threadpool_info

    limits = {info["num_threads"] for info in threadpool_info()}
    assert limits <= {1}, limits  # every BLAS/OpenMP pool of the worker runs one thread
    return bool(_SET_IN_THE_PARENT), os.environ.get("OPENBLAS_NUM_THREADS"), os.getpid()


def _fails(n: int) -> int:
    if n == 3:
        raise ValueError(f"task {n} is bad")
    return n


def test_results_come_back_in_task_order_whatever_finishes_first() -> None:
    tasks = [(n, 0.3 if n == 0 else 0.0) for n in range(6)]  # the first task finishes last
    done: list[int] = []
    assert run_tasks(_square_after, tasks, workers=2, progress=done.append) == [n * n for n in range(6)]
    assert sum(done) == 6
    assert run_tasks(_square_after, tasks) == [n * n for n in range(6)]  # in this process


def test_workers_are_spawned_with_one_blas_thread() -> None:
    _SET_IN_THE_PARENT.append(1)
    try:
        facts = run_tasks(_worker_facts, list(range(4)), workers=2)
    finally:
        _SET_IN_THE_PARENT.clear()
    assert not any(inherited for inherited, _, _ in facts)  # spawned, never forked from a threaded parent
    assert {env for _, env, _ in facts} == {"1"}
    assert os.getpid() not in {pid for _, _, pid in facts}


def test_a_failing_task_raises_its_own_error() -> None:
    with pytest.raises(ValueError, match="task 3 is bad"):
        run_tasks(_fails, list(range(6)), workers=2)
    with pytest.raises(ValueError, match="workers must be at least 1"):
        run_tasks(_fails, [1], workers=0)


def test_an_unreachable_scheduler_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("distributed", reason="dask is an optional extra: pip install 'vtlab[dask]'")
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT", "1s")
    with pytest.raises(RuntimeError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        run_tasks(_fails, [1], scheduler="tcp://127.0.0.1:9")


@pytest.mark.slow
def test_a_dask_cluster_gives_the_same_results_in_the_same_order() -> None:
    distributed = pytest.importorskip("distributed", reason="dask is an optional extra: pip install 'vtlab[dask]'")
    tasks = [(n, 0.2 if n == 0 else 0.0) for n in range(5)]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        done: list[int] = []
        results = run_tasks(_square_after, tasks, scheduler=cluster.scheduler_address, progress=done.append)
        facts = run_tasks(_worker_facts, [0, 1], scheduler=cluster.scheduler_address)
    assert results == [n * n for n in range(5)] and sum(done) == 5
    assert {env for _, env, _ in facts} == {"1"}  # Dask workers run one BLAS thread too


def _record_pid_then_sleep(task: tuple[str, int]) -> int:
    folder, n = task
    with open(os.path.join(folder, f"{os.getpid()}.pid"), "w") as f:
        f.write(str(n))
    time.sleep(120)  # far longer than the test waits: only the watch on the parent can end it early
    return n


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_workers_end_themselves_when_the_parent_is_killed(tmp_path: Path) -> None:
    script = (
        "from analysis.parallel import run_tasks\n"
        "from tests.analysis.test_parallel import _record_pid_then_sleep\n"
        f"run_tasks(_record_pid_then_sleep, [({str(tmp_path)!r}, n) for n in range(4)], workers=2)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], cwd=REPO)
    try:
        deadline = time.monotonic() + 60
        while len(list(tmp_path.glob("*.pid"))) < 2:
            assert parent.poll() is None, "the pool's parent ended before its workers started"
            assert time.monotonic() < deadline, "the workers never started"
            time.sleep(0.1)
        workers = [int(p.stem) for p in tmp_path.glob("*.pid")]
        parent.send_signal(signal.SIGTERM)  # no clean shutdown of the pool
        parent.wait(10)
        deadline = time.monotonic() + 15
        while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [pid for pid in workers if _alive(pid)], "workers outlived their killed parent"
    finally:
        parent.kill()
        for p in tmp_path.glob("*.pid"):
            if _alive(int(p.stem)):
                os.kill(int(p.stem), signal.SIGKILL)
