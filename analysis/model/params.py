"""Every parameter of the Sample-Simulate-Remember model, as one frozen value.

The defaults follow the structure of the published model (Allen, Smith & Tenenbaum, 2019/2020):
T = 5 proposals per real attempt, 5 noisy rollouts per proposal, at most 10 real attempts, an
object-based Gaussian prior and collision noise on contact direction and elasticity. The tuned
values (act threshold, prior spreads, noise sigmas) are starting points to be fitted against
people's first placements; they are stored exactly as given (scikit-learn's rule: no silent
clipping or rewriting), and ``validate()`` says what is wrong with a bad set.

Randomness never lives here: runs take a ``numpy.random.Generator``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from functools import cached_property
from typing import Any

from game.noise import NoiseParams
from game.settings import ORIGINAL, WorldSettings


@dataclass(frozen=True)
class ModelParams:
    """Parameters of one model configuration.

    act_threshold:    epsilon of the act rule, on the reward scale: act on a proposal as soon as the
                      mean reward of its rollouts reaches this value (1 = only imagined successes).
    n_proposals:      T, proposals considered per real attempt before acting on the best one.
    n_rollouts:       noisy simulations per proposal.
    max_attempts:     real attempts before the run counts as failed.
    sigma_x, sigma_y: spread (world units) of the object-based prior around an object's position.
    collision_direction, collision_elasticity: sigmas of the imagined rollouts' collision noise
                      (radians; restitution units).
    max_redraws:      illegal prior samples redrawn before falling back to uniform legal samples.
    n_candidates:     prior samples scored by Expected Improvement for each memory-guided proposal.
    ei_xi:            exploration margin of Expected Improvement (reward units).
    gp_length_scale, gp_amplitude: starting kernel hyper-parameters (world units; reward variance).
    gp_length_bounds, gp_amplitude_bounds: ranges the hyper-parameter fit may explore.
    noise_imagined, noise_real: observation noise variance of an imagined mean reward and of a real
                      outcome in the memory (a real outcome is trusted more).
    rest_time:        an imagined rollout ends once the scene has been still this long (s; 0 = run
                      to the time limit). Real attempts always run the full authoritative simulation.
    sleep_time:       imagined rollouts let a group of touching bodies that has been idle this long
                      fall asleep (s; Chipmunk's sleeping), and end once every body sleeps with no
                      goal timer running; ``math.inf`` = never, the authoritative semantics. Several
                      times faster on busy levels (benchmarks/physics.py); real attempts never sleep.
    settings:         engine settings of the real attempts; the imagined rollouts run
                      ``imagined_settings`` (these with ``sleep_time``).
    ssup_*:           the SSUP variant's policy (analysis.model.policy): rollouts per proposal,
                      imagined prior samples per tool to initialise it, probability of a prior
                      proposal, learning rate, weight of a real outcome, initial spread (units).
    """

    act_threshold: float = 0.6
    n_proposals: int = 5
    n_rollouts: int = 5
    max_attempts: int = 10
    sigma_x: float = 20.0
    sigma_y: float = 20.0
    collision_direction: float = 0.2
    collision_elasticity: float = 0.2
    max_redraws: int = 200
    n_candidates: int = 500
    ei_xi: float = 0.01
    gp_length_scale: float = 50.0
    gp_amplitude: float = 0.25
    gp_length_bounds: tuple[float, float] = (10.0, 300.0)
    gp_amplitude_bounds: tuple[float, float] = (0.01, 4.0)
    noise_imagined: float = 0.02
    noise_real: float = 0.005
    rest_time: float = 1.0
    sleep_time: float = 0.5
    ssup_rollouts: int = 4
    ssup_init: int = 3
    ssup_epsilon: float = 0.3
    ssup_lr: float = 0.5
    ssup_real_weight: float = 2.0
    ssup_sigma_init: float = 50.0
    settings: WorldSettings = field(default=ORIGINAL)

    @property
    def noise(self) -> NoiseParams:
        """The collision noise of an imagined rollout."""
        return NoiseParams(collision_direction=self.collision_direction, collision_elasticity=self.collision_elasticity)

    @cached_property
    def imagined_settings(self) -> WorldSettings:
        """The engine settings of an imagined rollout: ``settings`` with sleeping after ``sleep_time``."""
        # cached_property writes the instance __dict__ directly, which a frozen dataclass allows
        return self.settings.with_(sleep_time_threshold=self.sleep_time)

    def validate(self) -> ModelParams:
        """Return self, or raise ValueError naming the first bad parameter and its allowed range."""
        for name in ("n_proposals", "n_rollouts", "max_attempts", "n_candidates", "ssup_rollouts", "ssup_init"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"model parameter {name} must be an integer >= 1, got {value!r}")
        if not isinstance(self.max_redraws, int) or self.max_redraws < 0:
            raise ValueError(f"model parameter max_redraws must be an integer >= 0, got {self.max_redraws!r}")
        for name in (
            "sigma_x",
            "sigma_y",
            "gp_length_scale",
            "gp_amplitude",
            "noise_imagined",
            "noise_real",
            "ssup_lr",
            "ssup_real_weight",
            "ssup_sigma_init",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"model parameter {name} must be a finite number > 0, got {value!r}")
        if not (isinstance(self.rest_time, (int, float)) and math.isfinite(self.rest_time) and self.rest_time >= 0):
            raise ValueError(f"model parameter rest_time must be a finite number >= 0, got {self.rest_time!r}")
        if not (isinstance(self.sleep_time, (int, float)) and not math.isnan(self.sleep_time) and self.sleep_time > 0):
            raise ValueError(
                f"model parameter sleep_time must be a number > 0 (s; inf = never sleep), got {self.sleep_time!r}"
            )
        for name in ("act_threshold", "ei_xi", "collision_direction", "collision_elasticity"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"model parameter {name} must be a finite number, got {value!r}")
        if not (0 <= self.ssup_epsilon <= 1):
            raise ValueError(f"model parameter ssup_epsilon must be a probability in [0, 1], got {self.ssup_epsilon!r}")
        for name in ("gp_length_bounds", "gp_amplitude_bounds"):
            lo, hi = getattr(self, name)
            if not (0 < lo <= hi):
                raise ValueError(f"model parameter {name} must be (low, high) with 0 < low <= high, got {(lo, hi)}")
        _ = self.noise  # NoiseParams checks that the sigmas are >= 0
        return self

    def with_(self, **changes: Any) -> ModelParams:
        """A copy with some parameters changed (validated)."""
        return replace(self, **changes).validate()

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["settings"] = self.settings.as_dict()
        if math.isinf(self.sleep_time):
            d["sleep_time"] = None  # JSON has no infinity; None = never sleep, as in WorldSettings.as_dict
        return d

    @classmethod
    def from_strings(cls, pairs: Mapping[str, str] | Iterable[str], base: ModelParams | None = None) -> ModelParams:
        """Parameters from text on top of ``base``: the one parser of every command's ``--param NAME=VALUE``.

        ``pairs`` is either ``name -> text`` or the options themselves (``["act_threshold=0.7", ...]``;
        a later option of the same name wins). ValueError says which option is wrong and why.
        """
        if not isinstance(pairs, Mapping):
            items: dict[str, str] = {}
            for option in pairs:
                name, sep, value = option.partition("=")
                if not sep or not name.strip():
                    raise ValueError(f"--param {option!r}: write NAME=VALUE, e.g. --param act_threshold=0.7")
                items[name.strip()] = value.strip()
            pairs = items
        base = base or cls()
        known = {f.name: f for f in fields(cls) if f.name != "settings"}
        changes: dict[str, Any] = {}
        for name, text in pairs.items():
            if name == "max_time":
                changes["settings"] = base.settings.with_(max_time=_number(name, text))
                continue
            if name not in known:
                raise ValueError(f"unknown model parameter {name!r}; known: {', '.join(sorted(known))}, max_time")
            current = getattr(base, name)
            if isinstance(current, tuple):
                parts = text.split(",")
                if len(parts) != 2:
                    raise ValueError(f"model parameter {name} needs two numbers 'low,high', got {text!r}")
                changes[name] = (_number(name, parts[0]), _number(name, parts[1]))
            elif isinstance(current, int):
                try:
                    changes[name] = int(text)
                except ValueError:
                    raise ValueError(f"model parameter {name} needs an integer, got {text!r}") from None
            else:
                changes[name] = _number(name, text)
        return replace(base, **changes).validate()


def _number(name: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"model parameter {name} needs a number, got {text!r}") from None


DEFAULT_PARAMS = ModelParams()
