"""Engine settings: the stepping, clocks, solver parameters and contact handling of a run, as a frozen value.

The defaults are the original browser game and its engine (chipmunk-js 6.1), in which the published
human data were recorded: ``ORIGINAL_ENGINE``. ``CHIPMUNK7_CONTACTS`` keeps everything but the
contacts, which it leaves to Chipmunk 7. Every attempt stored by vtlab carries ``as_dict()`` of the
settings it was simulated with, so any row can be re-simulated later.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import pymunk

# recorded with every attempt; raised when the same settings can give different physics: 2 (2026-12-23), the
# original engine's candidate pairs from Chipmunk 7's tree instead of its spatial hash (runs without sleeping
# are unchanged bit for bit; with sleeping, or collision noise, they differ)
ENGINE_VERSION = f"vtlab-engine/2 pymunk-{pymunk.version}"


@dataclass(frozen=True)
class WorldSettings:
    """How a level is simulated.

    frame:        the observation frame of the game clock (s). Goal timers, the time of success and
                  the time limit are all counted on this clock.
    substep:      one physics step (s).
    substeps_per_frame: physics steps per frame. The original game computes the remainder as
                  ``substep % frame`` instead of ``frame % substep`` and so takes one extra step:
                  11 steps of 0.01 s per 0.1 s frame (physics runs 1.1x the reported clock).
                  ``None`` means ``round(frame / substep)`` (the intended, bug-free stepping).
    max_time:     time limit of a run on the frame clock (s).
    stop_on_success: end the run at the frame the goal condition is met (a run never stops early
                  otherwise; there is no at-rest detection, as in the original).
    gravity:      overrides the level's gravity when set (units/s^2, pointing down).
    iterations, collision_slop, collision_bias, collision_persistence: Chipmunk's solver defaults.
    sleep_time_threshold: bodies never sleep by default (the browser engine had no sleeping).
    late_static_contacts: reproduce the original engine's late contacts (game.late_contacts): a ball
                  or polygon that starts at rest does not touch some of the static shapes under
                  it until it first moves. False = Chipmunk 7's behaviour (touch from the start).
    original_narrow_phase: the original engine's broad and narrow phase (game.original_contacts):
                  every solid contact is the one chipmunk-js 6.1 generates (every penetrating
                  vertex of a polygon pair, at the pair's depth, matched from step to step by the
                  original's hashes) and the solver visits them in the original's order. Follows
                  the original step by step (docs/fidelity.md). False = Chipmunk 7's own contact
                  handling (the CHIPMUNK7_CONTACTS preset).
    """

    frame: float = 0.1
    substep: float = 0.01
    substeps_per_frame: int | None = 11
    max_time: float = 20.0
    stop_on_success: bool = True
    gravity: float | None = None
    iterations: int = 10
    collision_slop: float = 0.1
    collision_bias: float = field(default=(1.0 - 0.1) ** 60)
    collision_persistence: int = 3
    sleep_time_threshold: float = math.inf
    late_static_contacts: bool = True
    original_narrow_phase: bool = True

    def __post_init__(self) -> None:
        if not (self.frame > 0 and self.substep > 0 and self.max_time > 0):
            raise ValueError("frame, substep and max_time must be positive")
        if self.substeps_per_frame is not None and self.substeps_per_frame < 1:
            raise ValueError("substeps_per_frame must be at least 1")
        if self.iterations < 1:
            raise ValueError("iterations must be at least 1")

    @property
    def steps_per_frame(self) -> int:
        if self.substeps_per_frame is not None:
            return self.substeps_per_frame
        return max(1, round(self.frame / self.substep))

    def with_(self, **changes: Any) -> WorldSettings:
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        if math.isinf(d["sleep_time_threshold"]):
            d["sleep_time_threshold"] = None  # JSON has no infinity; None = never sleep
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> WorldSettings:
        d = dict(data)
        # an earlier, partial attempt at the original's contacts (replaced by original_narrow_phase);
        # recorded attempts always had it off, and off it changed nothing
        d.pop("original_contact_points", None)
        # settings recorded before original_narrow_phase existed ran Chipmunk 7's contacts, whatever the
        # default is now
        d.setdefault("original_narrow_phase", False)
        if d.get("sleep_time_threshold") is None:
            d["sleep_time_threshold"] = math.inf
        return cls(**d)


ORIGINAL_ENGINE = WorldSettings()
"""The original browser game, engine included (the default everywhere): its clock, stepping and solver
settings, and chipmunk-js 6.1's broad and narrow phase (game.original_contacts), which follows the original
engine step by step and reproduces the published human outcomes (docs/fidelity.md)."""

CHIPMUNK7_CONTACTS = ORIGINAL_ENGINE.with_(original_narrow_phase=False)
"""The original game's clock, stepping and solver settings on Chipmunk 7's own contact handling: not the
original engine (it parts from it within seconds in most scenes), kept as an option."""

DEFAULT = ORIGINAL_ENGINE
"""What every caller gets unless it asks for another preset."""

# The presets' former names, for code and records written against them: ORIGINAL was the original game's
# semantics on Chipmunk 7's contacts (not the original engine), FAITHFUL the original engine.
ORIGINAL = CHIPMUNK7_CONTACTS
FAITHFUL = ORIGINAL_ENGINE


def contacts_name(settings: WorldSettings) -> str:
    """Which contact handling these settings run, by the name of its preset (``original_engine`` or
    ``chipmunk7_contacts``), whatever else they change."""
    return "original_engine" if settings.original_narrow_phase else "chipmunk7_contacts"
