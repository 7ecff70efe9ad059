"""Which tool the model prefers: softmax weights over a level's tools, learned from outcomes.

A REINFORCE step per remembered outcome, as in SSUP's policy (Allen, Smith & Tenenbaum, PNAS 2020):
``logits += lr * (reward - baseline) * (onehot(tool) - p)``, the baseline being the running mean of
all rewards seen. A tool whose placements are imagined (or turn out) better than average gains
weight, one whose placements do worse loses it. SSUP's policy samples its tool from these weights;
SSR's GP memory uses them for its fresh prior samples (``GPMemory.sample_tool``), since a GP per
tool says how good a spot is, not how often the tool is worth a fresh look.
"""

from __future__ import annotations

import numpy as np


class ToolPreference:
    """Softmax weights over ``n_tools`` tools, uniform until outcomes arrive."""

    def __init__(self, n_tools: int):
        self.logits = np.zeros(n_tools)
        self.baseline = 0.0
        self.n_seen = 0

    def copy(self) -> ToolPreference:
        other = ToolPreference.__new__(ToolPreference)
        other.logits = self.logits.copy()
        other.baseline = self.baseline
        other.n_seen = self.n_seen
        return other

    def probabilities(self) -> np.ndarray:
        w = np.exp(self.logits - self.logits.max())
        return np.asarray(w / w.sum())

    def sample(self, rng: np.random.Generator) -> int:
        return int(rng.choice(len(self.logits), p=self.probabilities()))

    def update(self, tool: int, reward: float, lr: float) -> float:
        """One step towards (or away from) ``tool``; returns the outcome's advantage over the baseline."""
        self.n_seen += 1
        advantage = reward - self.baseline
        self.baseline += (reward - self.baseline) / self.n_seen  # running mean of all rewards
        onehot = np.zeros_like(self.logits)
        onehot[int(tool)] = 1.0
        self.logits += lr * advantage * (onehot - self.probabilities())
        return advantage
