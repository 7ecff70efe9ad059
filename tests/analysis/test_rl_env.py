"""The bandit environment: Gymnasium's checker, the paper's reward, the headless raster."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.rl.raster import BLACK, GREEN, RED, WHITE, render_scene, render_tool, render_tools
from game.simulate import Outcome, Result
from tests.analysis.gen_fixtures import push_level, real_level

gym = pytest.importorskip("gymnasium", reason="the RL environment needs the optional extra 'rl' (gymnasium)")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from analysis.rl.env import ENV_ID, VirtualToolsEnv, placement_reward  # noqa: E402


def _action(level, tool: str, x: float, y: float) -> dict[str, object]:  # type: ignore[no-untyped-def]
    return {
        "tool": list(level.tools).index(tool),
        "position": np.array([x / level.world.width, y / level.world.height], dtype=np.float32),
    }


@pytest.fixture(scope="module")
def levels():  # type: ignore[no-untyped-def]
    return [push_level("PushA"), push_level("PushB")]


def test_passes_gymnasiums_environment_checker(levels) -> None:  # type: ignore[no-untyped-def]
    env = gym.make(ENV_ID, levels=levels, scene_size=42, tool_size=16, disable_env_checker=True).unwrapped
    check_env(env)  # strict pytest turns any checker warning into a failure
    with_render = gym.make(ENV_ID, levels=levels, render_mode="rgb_array", disable_env_checker=True).unwrapped
    check_env(with_render)


def test_spaces_and_observation(levels) -> None:  # type: ignore[no-untyped-def]
    env = VirtualToolsEnv(levels)
    obs, info = env.reset(seed=0)
    assert obs["scene"].shape == (84, 84, 3) and obs["scene"].dtype == np.uint8
    assert obs["tools"].shape == (3, 32, 32, 3) and obs["tools"].dtype == np.uint8
    assert env.observation_space.contains(obs)
    assert info["level"] in {"PushA", "PushB"}


def test_illegal_placement_costs_ten_and_solving_costs_nothing(levels) -> None:  # type: ignore[no-untyped-def]
    env = VirtualToolsEnv(levels, scene_size=42, tool_size=16)
    env.reset(seed=0, options={"level": 0})
    level = env.level
    _, reward, terminated, truncated, info = env.step(_action(level, "square", 400, 100))  # inside the bench
    assert (reward, terminated, truncated, info["outcome"]) == (-10.0, True, False, "illegal")
    env.reset(options={"level": 0})
    _, reward, *_ = env.step({"tool": 0, "position": np.array([0.0, 0.5], dtype=np.float32)})  # on the border
    assert reward == -10.0
    sol = level.solutions[0]
    env.reset(options={"level": 0})
    _, reward, terminated, _, info = env.step(_action(level, sol.tool, sol.x, sol.y))
    assert (reward, terminated, info["outcome"]) == (0.0, True, "solved")


def test_a_tool_dropped_far_away_has_no_effect(levels) -> None:  # type: ignore[no-untyped-def]
    env = VirtualToolsEnv(levels, scene_size=42, tool_size=16)
    env.reset(seed=0, options={"level": 0})
    _, reward, _, _, info = env.step(_action(env.level, "bar", 470, 500))  # onto the far end of the bench
    assert info["outcome"] == "not_solved" and reward == -5.0


def test_reward_formula() -> None:
    assert placement_reward(Result(Outcome.ILLEGAL, reason="x")) == -10.0
    assert placement_reward(Result(Outcome.SOLVED, min_distance={"b": 0.0}, baseline_distance=50.0, reward=1.0)) == 0.0
    same = Result(Outcome.NOT_SOLVED, min_distance={"b": 50.2}, baseline_distance=50.0, reward=-0.004)
    assert placement_reward(same) == -5.0
    closer = Result(Outcome.NOT_SOLVED, min_distance={"b": 20.0}, baseline_distance=50.0, reward=0.6)
    assert placement_reward(closer) == pytest.approx(-2.0)
    farther = Result(Outcome.NOT_SOLVED, min_distance={"b": 80.0}, baseline_distance=50.0, reward=-0.6)
    assert placement_reward(farther) == -5.0
    barely = Result(Outcome.NOT_SOLVED, min_distance={"b": 49.8}, baseline_distance=50.0, reward=0.004)
    assert placement_reward(barely) == -5.0  # within the tolerance: no effect
    assert placement_reward(barely, no_effect_tolerance=0.1) == pytest.approx(-4.98)  # a (tiny) effect


def test_level_choice_is_seeded(levels) -> None:  # type: ignore[no-untyped-def]
    env = VirtualToolsEnv(levels * 3, scene_size=42, tool_size=16)
    env.reset(seed=5)
    first = [env.reset()[1]["level"] for _ in range(12)]
    env.reset(seed=5)
    assert [env.reset()[1]["level"] for _ in range(12)] == first
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"level": 99})


def test_bad_constructor_arguments_say_what_to_do(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match="at least one level"):
        VirtualToolsEnv([])
    with pytest.raises(ValueError, match="at least one level"):
        VirtualToolsEnv(tmp_path)  # an empty folder


def _colour_at(image: np.ndarray, level, x: float, y: float) -> tuple[int, ...]:  # type: ignore[no-untyped-def]
    s = image.shape[0]
    col = min(s - 1, int(x / level.world.width * s))
    row = min(s - 1, int((level.world.height - y) / level.world.height * s))
    return tuple(int(v) for v in image[row, col])


def test_raster_colours_each_role() -> None:
    level = push_level()
    img = render_scene(level, 120)
    assert img.shape == (120, 120, 3) and img.dtype == np.uint8
    assert _colour_at(img, level, 350, 175) == RED  # the ball
    assert _colour_at(img, level, 215, 45) == GREEN  # inside the goal cup
    assert _colour_at(img, level, 410, 80) == BLACK  # the static bench
    assert _colour_at(img, level, 100, 400) == WHITE  # empty air
    moved = render_scene(level, 120, poses={"Ball": (100.0, 400.0, 0.0)})
    assert _colour_at(moved, level, 100, 400) == RED and _colour_at(moved, level, 350, 175) == WHITE


def test_tool_images_share_one_scale() -> None:
    small = render_tool([[(-10, -10), (-10, 10), (10, 10), (10, -10)]], 32)
    big = render_tool([[(-40, -40), (-40, 40), (40, 40), (40, -40)]], 32)
    painted = lambda im: int((im.sum(axis=2) < 3 * 255).sum())  # noqa: E731
    assert painted(big) > 10 * painted(small) > 0
    assert render_tools(push_level(), 16).shape == (3, 16, 16, 3)


def test_env_runs_on_a_real_generated_level() -> None:
    from analysis.generators import TEMPLATES, generate

    base = real_level("Basic")
    levels, _ = generate(TEMPLATES["Basic"], [base], 1, seed=3)
    env = VirtualToolsEnv(levels, scene_size=42, tool_size=16)
    env.reset(seed=0)
    sol = env.level.solutions[0]
    assert env.step(_action(env.level, sol.tool, sol.x, sol.y))[1] == 0.0
