"""Every parameter of the Sample-Simulate-Remember model, as one frozen value.

The defaults follow the structure of the published model (Allen, Smith & Tenenbaum, 2019/2020):
T = 5 proposals per real attempt, 5 noisy rollouts per proposal, at most 10 real attempts, an
object-based prior and collision noise on contact direction and elasticity. The tuned values (act
threshold, prior spreads and uniform weight, noise sigmas) are the ones ``vtlab model fit`` found on
the published data; they live, with their provenance, in ``fitted_params.json`` beside this file,
and are the defaults of every ``ModelParams()``. Values are stored exactly as given
(scikit-learn's rule: no silent clipping or rewriting), and ``validate()`` says what is wrong with a
bad set.

Randomness never lives here: runs take a ``numpy.random.Generator``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from game.noise import NoiseParams
from game.settings import ORIGINAL_ENGINE, WorldSettings

FITTED_FILE = Path(__file__).with_name("fitted_params.json")
PRIOR_NAMES = (  # the object prior's parameters, in the order analysis.model.likelihood.score_prior takes them
    "sigma_x",
    "sigma_y",
    "prior_uniform",
    "prior_contact",
    "sigma_contact",
    "prior_edge",
    "prior_top",
    "sigma_top",
    "prior_support",
    "sigma_support",
    "tool_size",
    "object_size",
)
STAGE2_NAMES = (  # fitted under the full model (analysis.fit's stage 2), in the order it searches them
    "act_threshold",
    "collision_direction",
    "collision_elasticity",
    "explore_share",
    "tool_lr",
    "real_failure_discount",
    "gravity_noise",
    "fallback_recall",
    "placement_noise",
)
FITTED_NAMES = (*PRIOR_NAMES, *STAGE2_NAMES)  # what analysis/model/fitted_params.json holds
# what a fit written before the parameter existed stands for: the model as it was then
ADDED_LATER = {"tool_size": 0.0, "object_size": 0.0}  # uniform tools and objects


def fitted_file() -> dict[str, Any]:
    """The shipped fit: ``{"params": {name: value}, "provenance": {...}}`` (see ``vtlab model fit``)."""
    data: dict[str, Any] = json.loads(FITTED_FILE.read_text(encoding="utf-8"))
    missing = [n for n in FITTED_NAMES if n not in data.get("params", {}) and n not in ADDED_LATER]
    if missing:
        raise RuntimeError(f"{FITTED_FILE}: params lacks {', '.join(missing)}; re-run `vtlab model fit --ship`")
    return data


_FITTED: dict[str, float] = {**ADDED_LATER, **{n: float(v) for n, v in fitted_file()["params"].items()}}


@dataclass(frozen=True)
class PriorShape:
    """The object prior's spreads and shares (``analysis.model.prior``), as ``ModelParams`` names them without
    the ``prior_`` prefix, in ``PRIOR_NAMES``' order: the spread (world units) around an object's extent, the
    shares drawn uniformly, against an object, at an extent's ends, dropped from the top and resting under an
    object, and those clicks' spreads. Checked when made: the uniform, contact, top and support weights are
    >= 0 and sum below 1, the edge share is in [0, 1], every spread > 0; the message names the model
    parameter (``prior_uniform``, ...) and what it is."""

    sigma_x: float
    sigma_y: float
    uniform: float = 0.0
    contact: float = 0.0
    sigma_contact: float = 15.0
    edge: float = 0.0
    top: float = 0.0
    sigma_top: float = 10.0
    support: float = 0.0
    sigma_support: float = 3.0
    tool_size: float = 0.0  # ModelParams.tool_size: tools drawn in proportion to area ** tool_size
    object_size: float = 0.0  # ModelParams.object_size: objects chosen in proportion to box area ** object_size

    def __post_init__(self) -> None:
        def number(v: float) -> bool:
            return isinstance(v, (int, float)) and math.isfinite(v)

        uniform, contact, top, support = self.uniform, self.contact, self.top, self.support
        if not (number(uniform) and 0 <= uniform < 1):
            raise ValueError(f"the object prior's uniform weight (prior_uniform) must be in [0, 1), got {uniform!r}")
        if not (number(contact) and 0 <= contact and contact + uniform < 1):
            raise ValueError(
                "the object prior's contact weight (prior_contact) must be >= 0 with prior_contact + prior_uniform "
                f"< 1, got {contact!r} (prior_uniform {uniform!r})"
            )
        if not (number(top) and 0 <= top and top + contact + uniform < 1):
            raise ValueError(
                "the object prior's top weight (prior_top) must be >= 0 with prior_top + prior_contact + "
                f"prior_uniform < 1, got {top!r} (prior_contact + prior_uniform {contact + uniform!r})"
            )
        if not (number(support) and 0 <= support and support + top + contact + uniform < 1):
            raise ValueError(
                "the object prior's support weight (prior_support) must be >= 0 with prior_support + prior_top + "
                f"prior_contact + prior_uniform < 1, got {support!r} (the others {top + contact + uniform!r})"
            )
        if not (number(self.edge) and 0 <= self.edge <= 1):
            raise ValueError(f"the object prior's edge share (prior_edge) must be in [0, 1], got {self.edge!r}")
        for name in ("tool_size", "object_size"):
            if not number(getattr(self, name)):
                raise ValueError(f"the object prior's {name} must be a finite number, got {getattr(self, name)!r}")
        for name in ("sigma_x", "sigma_y", "sigma_contact", "sigma_top", "sigma_support"):
            value = getattr(self, name)
            if not (number(value) and value > 0):
                raise ValueError(f"the object prior's {name} must be a finite number > 0, got {value!r}")
        for name in self.__dataclass_fields__:  # stored as floats whatever number type was given
            object.__setattr__(self, name, float(getattr(self, name)))

    @property
    def sigma(self) -> np.ndarray:
        """(sigma_x, sigma_y) as an array."""
        return np.array([self.sigma_x, self.sigma_y], dtype=float)


@dataclass(frozen=True)
class ModelParams:
    """Parameters of one model configuration.

    act_threshold:    epsilon of the act rule, on the reward scale: act on a proposal as soon as its
                      value reaches this (1 = only imagined successes). With a memory the value is
                      the memory's posterior mean at the proposal, so what real attempts taught counts;
                      without one, the mean reward of its rollouts.
    n_proposals:      T, proposals considered per real attempt before acting on the best one.
    n_rollouts:       noisy simulations per proposal.
    max_attempts:     real attempts before the run counts as failed.
    sigma_x, sigma_y: spread (world units) of the object-based prior around an object's extent.
    prior_uniform:    share of the object prior's clicks drawn uniformly over the scene.
    prior_contact, sigma_contact: share of the object prior's clicks that put the tool against an
                      object (under, on top of, beside it), and their spread (world units).
    prior_edge:       share of the clicks around an object's extent that are drawn at its left or
                      right end (spread sigma_x) rather than anywhere across it: a support under a
                      plank's end, a weight dropped on a lever's end, a push at a tower's edge.
    prior_top, sigma_top: share of the object prior's clicks that drop the tool from the top of the
                      scene onto an object (x as around its extent; y as high as the tool fits, less
                      a half-normal of spread sigma_top, world units).
    prior_support, sigma_support: share of the object prior's clicks that put the tool under an
                      object, resting on what is below it (x as around the object's extent; y where
                      the tool, let down from the object's underside, would come to rest, plus a
                      half-normal of spread sigma_support; analysis.model.scene_boxes.support_heights).
    collision_direction, collision_elasticity: sigmas of the imagined rollouts' collision noise
                      (radians; restitution units).
    gravity_noise:    sigma of the imagined rollouts' factor on gravity (TruncNormal(1, sigma), >= 0;
                      the original model's third noise source, 0.1 in its Python defaults). Fitted
                      (``vtlab model fit --grid gravity_noise=...``, 2026-12-24, 40 runs, the other
                      values as shipped): 0 scored -20,288 at seed 2 and -20,346 at seed 1, 0.1
                      -20,340 and -20,480, 0.2 -20,385 and -20,382 (``analysis.fit``). So 0
                      ships: the data do not want imagination unsure of how fast things fall.
    placement_noise:  sigma (world units) of where an imagined rollout puts the tool: each rollout
                      shifts the click by N(0, sigma) in x and y (kept where it was when the shifted
                      spot is not a legal placement), so a solution that works only in a narrow
                      band is imagined as less sure than a broad one (people cannot foresee to the
                      unit where their tool will land). The real attempt goes where the model
                      clicked. Fitted (``vtlab model fit --grid placement_noise=...``, 2026-12-24,
                      40 runs, the other values as shipped): 0 scored -20,512 at seed 2 and -20,412
                      at seed 1, 5 -20,467 and -20,385, 10 -20,403 and -20,289, 15 -20,422 and
                      -20,348: 10 is the likelihood's best value at both seeds, inside the grid,
                      carried by the first placements. But the full model at 10 plays less like
                      people (250 runs per level, seed 1, against the shipped model's
                      docs/model.md): RMSE of attempts 2.09 against 2.01, attempts r 0.69 against
                      0.72, accuracy r 0.70 against 0.70; Prevention_A 6.36 attempts against 5.02
                      and Chaining 6.73 against 5.37 (people 2.85 and 4.22), SeeSaw solved 0.37
                      against 0.54 (people 0.70), Launch_A 5.68 against 5.52 (people 11.31). A
                      60-run screen (seed 7) had it the other way round (RMSE 2.03 against 2.09),
                      within that size's noise. So 0 stays: the issue's measure is the behaviour.
    max_redraws:      illegal prior samples redrawn before falling back to uniform legal samples.
    n_candidates:     prior samples scored by Expected Improvement for each memory-guided proposal.
    n_local_candidates: more EI candidates drawn around the best remembered points (to refine them).
    explore_share:    share of the proposals after the first that are fresh prior samples rather than
                      the best Expected Improvement among prior samples; fitted (``vtlab model fit``,
                      0.25-1: see ``analysis.fit``). Against 0 on the 20 original levels (20 runs each)
                      0.5 raised attempts r from 0.49 to 0.58 and accuracy r from 0.37 to 0.54 (EI
                      alone kept refining near misses). The other way, 0.25 against the shipped
                      0.75 (250 runs, seed 1, 2026-12-24) raised mean attempts on Catapult 6.24 ->
                      7.02, Chaining 6.00 -> 6.54, Prevention_A 4.54 -> 5.85 and Bridge 4.76 -> 6.42
                      (people 3.90, 4.22, 2.85, 4.64) and lowered them only on Launch_B (3.78 -> 3.05;
                      people 1.98): EI's proposals are worse than fresh prior samples there.
    ei_xi:            exploration margin of Expected Improvement (reward units).
    gp_length_scale, gp_amplitude: starting kernel hyper-parameters (world units; reward variance).
    gp_length_bounds, gp_amplitude_bounds: ranges the hyper-parameter fit may explore.
    noise_imagined, noise_real: observation noise variance of an imagined mean reward and of a real
                      outcome in the memory (a real outcome is trusted more).
    real_failure_discount: a real failure enters the memory at this share of its (bounded) reward:
                      it did not solve the level, however close it came, so its neighbourhood for
                      that tool is worth less than imagination said (0 = as little as doing nothing).
                      Searched by the fit (``vtlab model fit --grid real_failure_discount=...``; see
                      ``analysis.fit``), which prefers 0.8, and 0.8 ships. It sets the repeat rate more
                      than anything else measured: 0.8 against 0.5 (Full, 250 runs x 20 original
                      levels, seed 1, 2026-12-24, elasticity noise then 0.2) gave repeats 9.7 % against
                      5.2 % (people 12.2 %), RMSE 2.13 against 2.16, attempts r 0.69 against 0.68,
                      accuracy r 0.645 against 0.637. The replayed sessions lean the other way: a
                      participant's next placement scored -14.57 nats at 0.8 against -14.50 at 0.5.
                      Those figures predate the correction's fix (``GPMemory.add``: a real outcome's
                      residual against what imagination said of the action, at most 0 for a
                      failure; before, a failure beside a shrunk posterior raised its neighbourhood).
                      Since then, at 0.8 Full's repeats were 3.1 % (7.0 % before the fix; 1.2 %
                      with the refit of 2026-12-25, docs/model.md), and the fit still prefers 0.8
                      (seed 2: 0.5 -20,557, 0.8 -20,541, 1.0 -20,558).
    failure_reach:    how far (world units) what a real outcome taught corrects the imagined value of
                      nearby placements of the same tool (a Gaussian fall-off of this length). Not
                      fitted; 10 against 25 (same runs) changed nothing but the repeats (6.3 %), so
                      refining around a real near miss is not what the model lacks. Again with the
                      shipped parameters (2026-12-25; 40 runs per original level, seed 3): reach 25,
                      10 and 0.01 (no correction) gave accuracy r 0.85, 0.81, 0.86, attempts r 0.79,
                      0.77, 0.77 and repeats 1.3, 0.8, 3.4 % (people 12.2 %): differences within the
                      spread of 40-run figures (accuracy r 0.81 at 250 runs, seed 1).
    fallback_recall:  probability that an attempt whose T proposals all fall short of the act
                      threshold may act on a proposal of an earlier attempt instead, when the memory
                      now knows it to be worth more (``GPMemory.known_values``: the imagined value
                      corrected by the real outcomes since); 0 = the best of this attempt's T, as
                      the paper. Fitted (2026-12-24, 40 runs, two seeds, one stream per run): the
                      attempts term prefers 0 (seed 2: -2,630 against -2,637 at 1; seed 1: -2,623
                      against -2,639; first placements unchanged, as they must be), so 0 ships --
                      within the noise, not a sharp verdict (``analysis.fit``). At
                      60 runs x 20 levels (seed 7) 1 gave RMSE 2.11 (0: 2.09), attempts r 0.69
                      (0.70), accuracy r 0.73 (0.68) and repeats 13.8 % (6.7 %; people 12.2 %): it
                      takes up the near misses of earlier attempts again.
    tool_lr:          learning rate of the GP memory's tool weights (``analysis.model.tool_preference``):
                      every remembered value takes a REINFORCE step on softmax weights over the tools,
                      and a fresh prior sample draws its tool from them; 0 = tools stay uniform. Fitted
                      (``vtlab model fit --grid tool_lr=0,0.5,1,2``): 0 (see ``analysis.fit``). SSUP's
                      policy learns which tool works this way, but the distance reward hardly tells tools
                      apart where people do (Catapult: mean real reward of obj1 0.71, obj2 0.74, and only
                      obj2 solves). It does make the model keep its tool from one attempt to the next as
                      often as people do (on the levels below: 0.37 at 0, 0.42 at 0.5, 0.52 at 2; people
                      0.48). On Catapult, Chaining, Launch_A/B, Prevention_A, Bridge, Table_B and
                      Towers_B (Full, 100 runs each, seed 1, 2026-12-24), tool_lr 0 / 0.5 / 2 gave mean
                      attempts 5.70 / 5.79 / 5.88 (people 5.53), RMSE 2.60 / 2.41 / 2.57, attempts r
                      0.64 / 0.72 / 0.67, and Catapult 5.96 / 5.82 / 6.04 (people 3.90).
    tool_size:        how much the object prior prefers big tools: a fresh sample's tool (and an EI
                      candidate's) is drawn in proportion to its area ** tool_size; 0 = uniform over
                      the three, the paper's prior. People lean that way: the tool most of them placed
                      first is the largest on 13 of the 20 original levels. Fitted in stage 1 with the
                      rest of the prior (``analysis.fit``; 2026-12-24): 0.335, mean log-likelihood per
                      first placement -11.887 against -11.908 with uniform tools (the others hardly
                      move: sigma_x 19.9 against 20.6). Alone it did not ship: the full model at 0.335
                      against 0, the rest as then shipped (2026-12-24; RMSE of attempts / attempts r /
                      accuracy r): 250 runs, seed 1 2.04 / 0.73 / 0.67 against 1.99 / 0.73 / 0.73;
                      seed 2 1.97 / 0.74 / 0.74 against 2.10 / 0.70 / 0.64. It ships since 2026-12-25
                      with object_size, fitted beside it (0.328; see there).
    object_size:      how much the object prior prefers big objects: a click centres on a movable object
                      with a chance in proportion to the area of its bounding box ** object_size; 0 =
                      uniform over the objects, the paper's prior. On Table_B a third of the clicks
                      centre on the ball, the table top and its leg each, while 38 % of people's first
                      placements (50 % of all) sit under the table top, and the model's 9 %. Fitted in
                      stage 1 (``analysis.fit``; 2026-12-25, the legality grid at 5 units): 1.94 with
                      tool_size 0.32, mean log-likelihood per first placement -11.821 against -11.908
                      as then shipped (1.5 with the rest as then shipped: -11.844). The full model
                      with that stage-1 fit (the rest as then shipped) against as then shipped, 60 runs
                      at seeds 7 and 8 pooled (RMSE of attempts / attempts r / accuracy r / mean
                      attempts, people 4.67): 2.08 / 0.76 / 0.70 / 3.71 against 1.99 / 0.73 / 0.71 /
                      4.23: it solves faster where people centre on a big object (Catapult 3.9 against
                      5.6, people 3.9; Table_B solved in 35 % of runs against 17 %, people 58 %), and
                      too fast where they do not (Table_A 3.5, people 5.2; Unsupport 2.6, people 4.4).
                      So stage 2 was searched again with it (40 runs, seed 2): act_threshold 0.9, 1 x
                      collision_direction 0.05, 0.1, 0.2, then at 1 collision_direction 0.1, 0.15 x
                      collision_elasticity 0.4, 0.8, and 0.8, 1.2 in the shipping fit. 1 / 0.1 / 0.8
                      ships (-20,246 in the shipping fit, against 1.2 -20,336 and the old defaults
                      -20,541); 0.4 and 0.8 are not told apart by the objective (-20,246 and -20,192
                      to -20,246 over two stage-1 fits), but at 0.8 the model plays more like people
                      (60 runs at seeds 7 and 8 pooled: 1.87 / 0.76 / 0.71 / 4.29 against 2.03 / 0.78 /
                      0.72 / 3.71 at 0.4). The shipping stage 1 found 1.918 with tool_size 0.328
                      (-11.821 nats per first placement). docs/model.md is generated with it.
    rest_time:        an imagined rollout ends once the scene has been still this long (s; 0 = run
                      to the time limit). Real attempts always run the full authoritative simulation.
    sleep_time:       imagined rollouts let a group of touching bodies that has been idle this long
                      fall asleep (s; Chipmunk's sleeping), and end once every body sleeps with no
                      goal timer running; ``math.inf`` = never, the authoritative semantics. Several
                      times faster on busy levels (benchmarks/physics.py); real attempts never sleep.
    settings:         engine settings of the real attempts: the original engine, as the server runs a
                      participant's placement; the imagined rollouts run ``imagined_settings``.
    imagine_original_contacts: whether imagined rollouts use the original engine's contacts, as the
                      real attempts do (the default: the model imagines the physics people saw).
                      False gives Chipmunk 7's own contacts (a model run's CPU about the same: mean 0.66 s, 0.70 s).
    ssup_*:           the SSUP variant's policy (analysis.model.policy): rollouts per proposal,
                      imagined prior samples per tool to initialise it, probability of a prior
                      proposal, learning rate, weight of a real outcome, initial spread (units).
    """

    act_threshold: float = _FITTED["act_threshold"]
    n_proposals: int = 5
    n_rollouts: int = 5
    max_attempts: int = 10
    sigma_x: float = _FITTED["sigma_x"]
    sigma_y: float = _FITTED["sigma_y"]
    prior_uniform: float = _FITTED["prior_uniform"]
    prior_contact: float = _FITTED["prior_contact"]
    sigma_contact: float = _FITTED["sigma_contact"]
    prior_edge: float = _FITTED["prior_edge"]
    prior_top: float = _FITTED["prior_top"]
    sigma_top: float = _FITTED["sigma_top"]
    prior_support: float = _FITTED["prior_support"]
    sigma_support: float = _FITTED["sigma_support"]
    collision_direction: float = _FITTED["collision_direction"]
    collision_elasticity: float = _FITTED["collision_elasticity"]
    gravity_noise: float = _FITTED["gravity_noise"]
    placement_noise: float = _FITTED["placement_noise"]
    max_redraws: int = 200
    n_candidates: int = 500
    n_local_candidates: int = 100
    explore_share: float = _FITTED["explore_share"]
    ei_xi: float = 0.01
    gp_length_scale: float = 50.0
    gp_amplitude: float = 0.25
    gp_length_bounds: tuple[float, float] = (10.0, 300.0)
    gp_amplitude_bounds: tuple[float, float] = (0.01, 4.0)
    noise_imagined: float = 0.02
    noise_real: float = 0.005
    real_failure_discount: float = _FITTED["real_failure_discount"]
    failure_reach: float = 25.0
    fallback_recall: float = _FITTED["fallback_recall"]
    tool_lr: float = _FITTED["tool_lr"]
    tool_size: float = _FITTED["tool_size"]
    object_size: float = _FITTED["object_size"]
    rest_time: float = 1.0
    sleep_time: float = 0.5
    ssup_rollouts: int = 4
    ssup_init: int = 3
    ssup_epsilon: float = 0.3
    ssup_lr: float = 0.5
    ssup_real_weight: float = 2.0
    ssup_sigma_init: float = 50.0
    settings: WorldSettings = field(default=ORIGINAL_ENGINE)
    imagine_original_contacts: bool = True

    @property
    def noise(self) -> NoiseParams:
        """The noise of an imagined rollout: on its collisions and on gravity."""
        return NoiseParams(
            collision_direction=self.collision_direction,
            collision_elasticity=self.collision_elasticity,
            gravity=self.gravity_noise,
        )

    @property
    def prior_shape(self) -> PriorShape:
        """The object prior's spreads and shares."""
        return PriorShape(*(getattr(self, n) for n in PRIOR_NAMES))

    @cached_property
    def imagined_settings(self) -> WorldSettings:
        """The engine settings of an imagined rollout: ``settings`` with sleeping after ``sleep_time``, on
        Chipmunk 7's own contacts when ``imagine_original_contacts`` is off."""
        # cached_property writes the instance __dict__ directly, which a frozen dataclass allows
        contacts = self.settings.original_narrow_phase and self.imagine_original_contacts
        return self.settings.with_(sleep_time_threshold=self.sleep_time, original_narrow_phase=contacts)

    def validate(self) -> ModelParams:
        """Return self, or raise ValueError naming the first bad parameter and its allowed range."""
        for name in ("n_proposals", "n_rollouts", "max_attempts", "n_candidates", "ssup_rollouts", "ssup_init"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"model parameter {name} must be an integer >= 1, got {value!r}")
        for name in ("max_redraws", "n_local_candidates"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0:
                raise ValueError(f"model parameter {name} must be an integer >= 0, got {value!r}")
        for name in (
            "sigma_x",
            "sigma_y",
            "gp_length_scale",
            "gp_amplitude",
            "noise_imagined",
            "noise_real",
            "failure_reach",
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
        for name in (
            "act_threshold",
            "ei_xi",
            "collision_direction",
            "collision_elasticity",
            "gravity_noise",
            "placement_noise",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"model parameter {name} must be a finite number, got {value!r}")
        if not (isinstance(self.explore_share, (int, float)) and 0 <= self.explore_share <= 1):
            raise ValueError(f"model parameter explore_share must be a share in [0, 1], got {self.explore_share!r}")
        _ = self.prior_shape  # made, and so checked: the object prior's shares and spreads
        if not (isinstance(self.real_failure_discount, (int, float)) and 0 <= self.real_failure_discount <= 1):
            raise ValueError(
                f"model parameter real_failure_discount must be in [0, 1], got {self.real_failure_discount!r}"
            )
        if not (isinstance(self.fallback_recall, (int, float)) and 0 <= self.fallback_recall <= 1):
            raise ValueError(f"model parameter fallback_recall must be a share in [0, 1], got {self.fallback_recall!r}")
        if not (isinstance(self.tool_lr, (int, float)) and math.isfinite(self.tool_lr) and self.tool_lr >= 0):
            raise ValueError(f"model parameter tool_lr must be a finite number >= 0, got {self.tool_lr!r}")
        if not (0 <= self.ssup_epsilon <= 1):
            raise ValueError(f"model parameter ssup_epsilon must be a probability in [0, 1], got {self.ssup_epsilon!r}")
        for name in ("gp_length_bounds", "gp_amplitude_bounds"):
            lo, hi = getattr(self, name)
            if not (0 < lo <= hi):
                raise ValueError(f"model parameter {name} must be (low, high) with 0 < low <= high, got {(lo, hi)}")
        for name in ("collision_direction", "collision_elasticity", "gravity_noise", "placement_noise"):
            sigma = getattr(self, name)
            if sigma < 0:
                raise ValueError(f"model parameter {name} is a noise sigma and must be >= 0, got {sigma!r}")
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
            elif isinstance(current, bool):
                if text.lower() not in ("true", "false", "1", "0"):
                    raise ValueError(f"model parameter {name} needs true or false, got {text!r}")
                changes[name] = text.lower() in ("true", "1")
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
