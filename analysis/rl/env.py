"""The game as a contextual bandit for model-free RL (Gymnasium), as in Allen et al.'s PPO baseline.

An episode is one placement: ``reset`` draws a level from the environment's set and shows it,
``step`` places one tool and ends the episode with the paper's reward.

Observation (a Dict): ``scene`` (S, S, 3) uint8, the level drawn by ``raster.render_scene``;
``tools`` (3, T, T, 3) uint8, the level's three tools in file order at one common scale.
Action (a Dict): ``tool`` Discrete(3), the tool's index in file order; ``position`` Box [0, 1]^2,
the click point as a fraction of the world's width and height (values outside are clipped).

Reward (``placement_reward``):
  -10  illegal placement (outside the world or overlapping anything);
   -5  no effect: the targets' closest approach to the goal is within ``no_effect_tolerance``
       world units of the no-action run's (the tool changed nothing that matters), or worse;
    0  solved;
  otherwise ``5 * (r - 1)`` clipped to [-5, 0], where ``r`` is the game's ``Result.reward``
       (1 - dmin / dmin_no_action): the closer the target came to the goal, the nearer to 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from analysis.rl.raster import render_scene, render_tools
from game.level import Level, load_levels
from game.settings import DEFAULT, WorldSettings
from game.simulate import Outcome, Placement, Result, simulate

ILLEGAL_REWARD = -10.0
NO_EFFECT_REWARD = -5.0
SUCCESS_REWARD = 0.0
NO_EFFECT_TOLERANCE = 0.5  # world units
ENV_ID = "vtlab/VirtualTools-v0"


def placement_reward(result: Result, no_effect_tolerance: float = NO_EFFECT_TOLERANCE) -> float:
    """The paper's reward for one simulated placement (see the module docstring)."""
    if result.outcome is Outcome.ILLEGAL:
        return ILLEGAL_REWARD
    if result.outcome is Outcome.SOLVED:
        return SUCCESS_REWARD
    if result.min_distance and result.baseline_distance is not None:
        dmin = min(result.min_distance.values())
        if abs(dmin - result.baseline_distance) <= no_effect_tolerance:
            return NO_EFFECT_REWARD
    model = result.reward if result.reward is not None else 0.0
    return float(np.clip(5.0 * (model - 1.0), -5.0, 0.0))


class VirtualToolsEnv(gym.Env[dict[str, np.ndarray], dict[str, Any]]):
    """One placement on a level drawn uniformly from ``levels`` (see the module docstring).

    ``levels`` is a list of levels or a folder of level files (e.g. the output of ``vtlab levels generate``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        levels: Sequence[Level] | str | Path,
        scene_size: int = 84,
        tool_size: int = 32,
        settings: WorldSettings = DEFAULT,
        no_effect_tolerance: float = NO_EFFECT_TOLERANCE,
        stop_at_rest: float = 1.0,
        render_mode: str | None = None,
    ):
        if isinstance(levels, (str, Path)):
            levels = list(load_levels(levels).values())
        if not levels:
            raise ValueError("VirtualToolsEnv needs at least one level (a list of levels or a folder of level files)")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        self.levels = list(levels)
        self.scene_size = scene_size
        self.tool_size = tool_size
        self.settings = settings
        self.no_effect_tolerance = no_effect_tolerance
        # a scene at rest stays at rest, so ending such runs early changes no reward (see game.simulate)
        self.stop_at_rest = stop_at_rest
        self.render_mode = render_mode
        self.observation_space = spaces.Dict(  # type: ignore[assignment]
            {
                "scene": spaces.Box(0, 255, (scene_size, scene_size, 3), np.uint8),
                "tools": spaces.Box(0, 255, (3, tool_size, tool_size, 3), np.uint8),
            }
        )
        self.action_space = spaces.Dict(
            {"tool": spaces.Discrete(3), "position": spaces.Box(0.0, 1.0, (2,), np.float32)}
        )
        self._obs_cache: dict[int, dict[str, np.ndarray]] = {}
        self._index: int | None = None

    @property
    def level(self) -> Level:
        """The level of the current episode (call ``reset`` first)."""
        if self._index is None:
            raise RuntimeError("call reset() before using the environment")
        return self.levels[self._index]

    @property
    def level_index(self) -> int:
        """The index in ``levels`` of the current episode's level."""
        if self._index is None:
            raise RuntimeError("call reset() before using the environment")
        return self._index

    def _observe(self, index: int) -> dict[str, np.ndarray]:
        obs = self._obs_cache.get(index)
        if obs is None:
            level = self.levels[index]
            obs = {"scene": render_scene(level, self.scene_size), "tools": render_tools(level, self.tool_size)}
            self._obs_cache[index] = obs
        return {k: v.copy() for k, v in obs.items()}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Draw a level (``options={"level": i}`` picks the i-th) and return its observation."""
        super().reset(seed=seed)
        if options and "level" in options:
            index = int(options["level"])
            if not 0 <= index < len(self.levels):
                raise ValueError(f"options['level'] must be in 0..{len(self.levels) - 1}, not {index}")
        else:
            index = int(self.np_random.integers(len(self.levels)))
        self._index = index
        return self._observe(index), {"level": self.levels[index].id}

    def to_placement(self, action: dict[str, Any]) -> Placement:
        """The game placement of an action (position clipped to [0, 1] and scaled to the world)."""
        level = self.level
        tools = list(level.tools)
        k = int(np.asarray(action["tool"]).item())
        if not 0 <= k < len(tools):
            raise ValueError(f"action['tool'] must be 0, 1 or 2, not {k}")
        fx, fy = np.clip(np.asarray(action["position"], dtype=np.float64).reshape(2), 0.0, 1.0)
        return Placement(tools[k], float(fx) * level.world.width, float(fy) * level.world.height)

    def step(self, action: dict[str, Any]) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Place the tool, simulate, and end the episode with the reward."""
        placement = self.to_placement(action)
        result = simulate(self.level, placement, settings=self.settings, record_every=0, stop_at_rest=self.stop_at_rest)
        reward = placement_reward(result, self.no_effect_tolerance)
        info = {
            "level": self.level.id,
            "tool": placement.tool,
            "x": placement.x,
            "y": placement.y,
            "outcome": result.outcome.value,
            "reason": result.reason,
            "model_reward": result.reward,
        }
        assert self._index is not None
        return self._observe(self._index), reward, True, False, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._index is None:
            return None
        return render_scene(self.level, max(self.scene_size, 256))


def register() -> None:
    """Register ``ENV_ID`` with Gymnasium (``gymnasium.make(ENV_ID, levels=...)``); idempotent."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="analysis.rl.env:VirtualToolsEnv")


register()
