"""SSUP's memory (Allen, Smith & Tenenbaum, PNAS 2020): a Gaussian-mixture policy, learned by REINFORCE.

The policy has one 2-D Gaussian per tool (mean and per-axis spread of the click) and softmax tool
weights. It starts centred on the level's movable objects with a wide spread, is initialised from a
few imagined prior samples per tool, and after every imagined or real outcome takes one policy-
gradient step: ``theta += lr * (reward - baseline) * grad log pi(action)``, the baseline being the
running mean reward. With probability ``ssup_epsilon`` a proposal comes from the prior instead.

The steps on the Gaussian's mean and log-spread are scaled by the variance (a natural-gradient
form), so ``ssup_lr`` means the same thing in world units whatever the current spread.
"""

from __future__ import annotations

import numpy as np

from analysis.model.params import ModelParams
from analysis.model.prior import Prior
from analysis.model.tool_preference import ToolPreference

# Spreads kept within these bounds (world units): a policy that collapses cannot explore any more,
# one wider than the scene is no policy at all.
_MIN_SIGMA, _MAX_SIGMA = 3.0, 300.0


class PolicyMemory:
    """A policy over (tool, x, y) that moves towards rewarded actions."""

    def __init__(self, prior: Prior, params: ModelParams):
        self.params = params
        n = len(prior.tools)
        centres = getattr(prior, "centres", np.empty((0, 2)))
        centre = centres.mean(axis=0) if len(centres) else np.array([prior.width / 2, prior.height / 2])
        self.tool_weights = ToolPreference(n)
        self.mu = np.tile(centre, (n, 1)).astype(float)
        self.log_sigma = np.full((n, 2), np.log(params.ssup_sigma_init))
        self.initialised = False

    def __len__(self) -> int:
        return self.tool_weights.n_seen

    def copy(self) -> PolicyMemory:
        other = PolicyMemory.__new__(PolicyMemory)
        other.params = self.params
        other.tool_weights = self.tool_weights.copy()
        other.mu = self.mu.copy()
        other.log_sigma = self.log_sigma.copy()
        other.initialised = self.initialised
        return other

    def tool_probabilities(self) -> np.ndarray:
        return self.tool_weights.probabilities()

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One action from the policy (legal or not)."""
        t = self.tool_weights.sample(rng)
        xy = self.mu[t] + rng.normal(0.0, 1.0, size=2) * np.exp(self.log_sigma[t])
        return np.array([t, xy[0], xy[1]])

    def propose(self, prior: Prior, rng: np.random.Generator) -> np.ndarray:
        """A legal proposal: from the prior with probability ssup_epsilon, else from the policy."""
        if rng.random() < self.params.ssup_epsilon:
            return prior.sample(rng)
        for _ in range(prior.max_redraws + 1):
            a = self.sample(rng)
            if prior.is_legal(int(a[0]), float(a[1]), float(a[2])):
                return a
        return prior.sample(rng)  # the policy sits on an obstacle: fall back to the prior

    def add(self, tool: int, x: float, y: float, reward: float, *, real: bool) -> None:
        """One REINFORCE step towards (or away from) the action, weighted by its advantage."""
        lr = self.params.ssup_lr * (self.params.ssup_real_weight if real else 1.0)
        t = int(tool)
        advantage = self.tool_weights.update(t, reward, lr)
        sigma2 = np.exp(2 * self.log_sigma[t])
        diff = np.array([x, y]) - self.mu[t]
        self.mu[t] += lr * advantage * diff  # = sigma^2 * d log pi / d mu
        self.log_sigma[t] += 0.5 * lr * advantage * (diff**2 / sigma2 - 1.0)
        self.log_sigma[t] = np.clip(self.log_sigma[t], np.log(_MIN_SIGMA), np.log(_MAX_SIGMA))

    def refit(self) -> None:
        """Nothing to refit: the policy learns with every outcome."""
