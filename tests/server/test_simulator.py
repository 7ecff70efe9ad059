"""The simulation workers: each answer reaches the thread that asked, and a worker that dies is replaced."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import pytest

from server.experiment import Experiment
from server.samples import ILLEGAL, MISSING, SOLVING
from server.simulator import SimulationUnavailable, Simulator


def test_concurrent_runs_each_get_their_own_answer(experiment: Experiment) -> None:
    inline = Simulator(experiment.levels.values(), workers=0)
    tasks = [(lv.content_hash, tool, *xy) for lv in experiment.levels.values() for tool in ("obj1", "obj2")
             for xy in (SOLVING, MISSING, ILLEGAL)]
    expected = [inline.run(*t, settings=experiment.settings) for t in tasks]
    sim = Simulator(experiment.levels.values(), workers=2)
    try:
        with ThreadPoolExecutor(8) as threads:  # more threads than workers: they queue for a free one
            got = list(threads.map(lambda t: sim.run(*t, settings=experiment.settings), tasks * 3))
    finally:
        sim.close()
    assert got == expected * 3  # bit for bit, and in the order asked


def test_a_dead_worker_is_answered_unavailable_then_replaced(experiment: Experiment) -> None:
    level = next(iter(experiment.levels.values()))
    sim = Simulator(experiment.levels.values(), workers=1)
    try:
        sim.warm_up()
        sim._all[0].process.kill()  # as the OS's out-of-memory killer would
        sim._all[0].process.join()
        with pytest.raises(SimulationUnavailable, match="stopped"):
            sim.run(level.content_hash, "obj1", *SOLVING, settings=experiment.settings)
        assert sim.run(level.content_hash, "obj1", *SOLVING, settings=experiment.settings).outcome == "solved"
        assert len(sim._all) == 1
    finally:
        sim.close()
    assert not sim._all


def test_an_error_inside_a_worker_reaches_the_caller_and_the_worker_goes_on(experiment: Experiment) -> None:
    level = next(iter(experiment.levels.values()))
    sim = Simulator(experiment.levels.values(), workers=1)
    try:
        with pytest.raises(KeyError):
            sim.run("no-such-level", "obj1", *SOLVING, settings=experiment.settings)
        worker = sim._all[0]
        assert sim.run(level.content_hash, "obj1", *MISSING, settings=experiment.settings).outcome == "not_solved"
        assert sim._all == [worker]  # the same process: an engine error is not a dead worker
    finally:
        sim.close()
