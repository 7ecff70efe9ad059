"""The Virtual Tools world: level format, pymunk physics, placement rules, goals and noise.

This package is the domain: it imports pymunk, numpy and pydantic only, never a web, database or
drawing library. Everything else in vtlab (server, browser client, model, analysis) stands on it.

    level = load_level("levels/Basic.json")
    result = simulate(level, Placement("obj1", 90, 400))            # authoritative run
    noisy = simulate(level, p, noise=MODEL_DEFAULT, rng=np.random.default_rng(0))
"""

from game.legality import Legality, check_placement
from game.level import Level, LevelError, json_schema, load_level, load_levels, parse_level
from game.noise import MODEL_DEFAULT, NO_NOISE, NoiseParams
from game.settings import CHIPMUNK7_CONTACTS, DEFAULT, ENGINE_VERSION, ORIGINAL, ORIGINAL_ENGINE, WorldSettings
from game.simulate import Outcome, Placement, Result, Trajectory, no_action_distance, simulate

__all__ = [
    "CHIPMUNK7_CONTACTS",
    "DEFAULT",
    "ENGINE_VERSION",
    "MODEL_DEFAULT",
    "NO_NOISE",
    "ORIGINAL",
    "ORIGINAL_ENGINE",
    "Legality",
    "Level",
    "LevelError",
    "NoiseParams",
    "Outcome",
    "Placement",
    "Result",
    "Trajectory",
    "WorldSettings",
    "check_placement",
    "json_schema",
    "load_level",
    "load_levels",
    "no_action_distance",
    "parse_level",
    "simulate",
]
