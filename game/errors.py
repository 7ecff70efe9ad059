"""Errors of a simulation that could not be run as specified."""

from __future__ import annotations


class SimulationError(RuntimeError):
    """A run failed inside the engine (a callback raised, or the compiled contacts reported an error).

    Nothing about such a run is an outcome: callers report the error, never a result."""
