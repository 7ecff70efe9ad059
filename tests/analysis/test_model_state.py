"""``ModelState``: the model's predictive distribution over the next placement, and its parameters."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from analysis.model.agent import ModelState
from analysis.model.params import ModelParams
from game import check_placement
from tests.analysis.model_helpers import FAST, one_blas_thread, push_level


def test_sample_next_is_legal_reproducible_and_leaves_the_state_alone() -> None:
    level = push_level()
    state = ModelState(level, "pm", FAST)
    state.observe_real("bar", 250.0, 300.0, 0.0, solved=False)
    state.observe_real(0, 480.0, 320.0, -0.1, solved=False)
    assert state.memory is not None
    before = len(state.memory)
    a = state.sample_next(25, np.random.default_rng(1))
    b = state.sample_next(25, np.random.default_rng(1))
    assert a.shape == (25, 3)
    np.testing.assert_array_equal(a, b)
    assert len(state.memory) == before and state.n_real == 2
    for tool, x, y in a:
        assert check_placement(level, state.tools[int(tool)], x, y).legal


def test_full_model_samples_imagine_on_a_private_memory() -> None:
    state = ModelState(push_level(), "full", FAST.with_(act_threshold=0.3))
    state.observe_real("box", 250.0, 300.0, 0.0, solved=False)
    assert state.memory is not None
    samples = state.sample_next(3, np.random.default_rng(0))
    assert samples.shape == (3, 3) and len(state.memory) == 1


def test_failures_push_the_predicted_placements_away() -> None:
    """After many real failures with one tool near the ball, P+M proposes elsewhere more often."""
    level = push_level(block=False)
    fresh = ModelState(level, "pm", FAST)
    taught = ModelState(level, "pm", FAST)
    rng = np.random.default_rng(0)
    for _ in range(8):
        taught.observe_real("wedge", 240.0 + rng.normal(0, 15), 300.0 + rng.normal(0, 15), -0.5, solved=False)
    wedge = fresh.tools.index("wedge")
    share_fresh = np.mean(fresh.sample_next(60, np.random.default_rng(2))[:, 0] == wedge)
    share_taught = np.mean(taught.sample_next(60, np.random.default_rng(2))[:, 0] == wedge)
    assert share_taught < share_fresh


def test_observe_real_checks_the_tool() -> None:
    state = ModelState(push_level(), "full", FAST)
    with pytest.raises(ValueError, match="unknown tool 'hammer'"):
        state.observe_real("hammer", 1.0, 2.0, 0.0, solved=False)


def test_parameters_are_stored_unchanged_and_validated() -> None:
    p = ModelParams(sigma_x=12.5, act_threshold=0.75)
    assert p.sigma_x == 12.5 and p.act_threshold == 0.75
    assert p.noise.collision_direction == p.collision_direction
    with pytest.raises(ValueError, match="n_rollouts must be an integer >= 1"):
        ModelParams(n_rollouts=0).validate()
    with pytest.raises(ValueError, match="sigma_y must be a finite number > 0"):
        p.with_(sigma_y=float("nan"))
    with pytest.raises(ValueError, match="gp_length_bounds"):
        p.with_(gp_length_bounds=(5.0, 1.0))
    parsed = ModelParams.from_strings({"n_proposals": "3", "gp_length_bounds": "5,50", "max_time": "7"})
    assert parsed.n_proposals == 3 and parsed.gp_length_bounds == (5.0, 50.0) and parsed.settings.max_time == 7.0
    with pytest.raises(ValueError, match="needs an integer"):
        ModelParams.from_strings({"n_proposals": "3.5"})
    assert ModelParams().as_dict()["settings"]["max_time"] == 20.0


def test_sleep_time_is_validated_and_only_the_imagined_settings_sleep() -> None:
    p = ModelParams()
    assert p.sleep_time == 0.5 and p.settings.sleep_time_threshold == math.inf
    # real attempts and imagination both run the original engine; imagination also sleeps
    assert p.settings.original_narrow_phase and p.imagined_settings.original_narrow_phase
    assert p.imagined_settings == p.settings.with_(sleep_time_threshold=0.5)
    assert p.imagined_settings is p.imagined_settings  # built once
    chipmunk7 = p.with_(imagine_original_contacts=False)
    assert chipmunk7.imagined_settings == p.settings.with_(sleep_time_threshold=0.5, original_narrow_phase=False)
    never = p.with_(sleep_time=math.inf)
    assert never.imagined_settings == never.settings
    assert never.as_dict()["sleep_time"] is None
    json.dumps(never.as_dict(), allow_nan=False)  # a cache key must be plain JSON
    for bad in (0.0, -1.0, float("nan"), -math.inf):
        with pytest.raises(ValueError, match="sleep_time must be a number > 0"):
            p.with_(sleep_time=bad)
    assert ModelParams.from_strings({"sleep_time": "inf"}).sleep_time == math.inf
    assert ModelParams.from_strings({"sleep_time": "2"}).imagined_settings.sleep_time_threshold == 2.0
    with pytest.raises(ValueError, match="sleep_time"):
        ModelParams.from_strings({"sleep_time": "nan"})
    assert p.as_dict()["sleep_time"] == 0.5 and p.as_dict() != never.as_dict()


def test_defaults_have_the_papers_structure() -> None:
    p = ModelParams()
    assert (p.n_proposals, p.n_rollouts, p.max_attempts) == (5, 5, 10)


__all__ = ["one_blas_thread"]  # the module-wide fixture from model_helpers
