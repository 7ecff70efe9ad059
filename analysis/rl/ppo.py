"""PPO for the one-placement game (PyTorch, CPU), with the network of Allen et al.'s RL baseline.

Network: the scene goes through the Atari ("Nature DQN") convolutional stack (32 8x8/4, 64 4x4/2,
64 3x3/1); each tool image through a smaller three-layer convolutional net whose weights are
shared across the three tools; the features are fused late (concatenated). Two fully connected
layers of 100 units predict the mean placement position (a Gaussian policy with a learned
log-std, means squashed into [0, 1] by a sigmoid); a separate head gives categorical logits over
the tools, and another the state value (PPO's critic).

Each episode is one step (a contextual bandit), so the return is the reward itself and the
advantage is ``reward - V(observation)``; PPO's clipped surrogate does the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical, Normal

REWARD_SCALE = 5.0  # the critic's unit: V(s) estimates reward / REWARD_SCALE


def scene_encoder() -> nn.Sequential:
    """The Nature DQN convolutional stack (Mnih et al. 2015)."""
    return nn.Sequential(
        nn.Conv2d(3, 32, 8, stride=4), nn.ReLU(),
        nn.Conv2d(32, 64, 4, stride=2), nn.ReLU(),
        nn.Conv2d(64, 64, 3, stride=1), nn.ReLU(),
        nn.Flatten(),
    )  # fmt: skip


def tool_encoder() -> nn.Sequential:
    """A smaller net with the same number of convolutional layers, for one tool image."""
    return nn.Sequential(
        nn.Conv2d(3, 16, 4, stride=2), nn.ReLU(),
        nn.Conv2d(16, 32, 3, stride=2), nn.ReLU(),
        nn.Conv2d(32, 32, 3, stride=1), nn.ReLU(),
        nn.Flatten(),
    )  # fmt: skip


def _to_chw(images: torch.Tensor) -> torch.Tensor:
    """uint8 (..., H, W, 3) to float (..., 3, H, W) in [0, 1]."""
    return images.float().div(255.0).movedim(-1, -3)


class PolicyNet(nn.Module):
    """The paper's actor-critic network; ``forward`` gives (position mean, log-std, tool logits, value)."""

    def __init__(
        self, scene_size: int = 84, tool_size: int = 32, n_tools: int = 3, hidden: int = 100, init_std: float = 0.2
    ):
        super().__init__()
        self.n_tools = n_tools
        self.scene_net = scene_encoder()
        self.tool_net = tool_encoder()  # one net, applied to every tool: weights are shared
        with torch.no_grad():
            scene_dim = self.scene_net(torch.zeros(1, 3, scene_size, scene_size)).shape[1]
            tool_dim = self.tool_net(torch.zeros(1, 3, tool_size, tool_size)).shape[1]
        fused = scene_dim + n_tools * tool_dim
        self.position = nn.Sequential(
            nn.Linear(fused, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 2)
        )
        self.log_std = nn.Parameter(torch.full((2,), math.log(init_std)))
        self.tool_head = nn.Sequential(nn.Linear(fused, hidden), nn.ReLU(), nn.Linear(hidden, n_tools))
        self.value_head = nn.Sequential(nn.Linear(fused, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def features(self, scene: torch.Tensor, tools: torch.Tensor) -> torch.Tensor:
        """Late fusion: scene features next to each tool's features. scene (B,S,S,3), tools (B,3,T,T,3) uint8."""
        b = scene.shape[0]
        s = self.scene_net(_to_chw(scene))
        t = self.tool_net(_to_chw(tools).flatten(0, 1)).reshape(b, -1)
        return torch.cat([s, t], dim=1)

    def forward(
        self, scene: torch.Tensor, tools: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        f = self.features(scene, tools)
        mean = torch.sigmoid(self.position(f))
        return mean, self.log_std.expand_as(mean), self.tool_head(f), self.value_head(f).squeeze(-1)

    def distributions(self, scene: torch.Tensor, tools: torch.Tensor) -> tuple[Normal, Categorical, torch.Tensor]:
        mean, log_std, logits, value = self(scene, tools)
        return Normal(mean, log_std.exp()), Categorical(logits=logits), value


@dataclass(frozen=True)
class PPOConfig:
    """PPO's settings; the learning rate and batch are the paper's (1e-5, 128)."""

    learning_rate: float = 1e-5
    batch_size: int = 128  # episodes (= placements) per update
    minibatch_size: int = 32
    epochs: int = 4
    clip: float = 0.2
    value_coef: float = 0.5
    entropy_coef: float = 0.01
    max_grad_norm: float = 0.5
    init_std: float = 0.2


@dataclass
class Batch:
    scene: torch.Tensor
    tools: torch.Tensor
    tool: torch.Tensor
    position: torch.Tensor  # the unclipped Gaussian sample
    log_prob: torch.Tensor
    reward: torch.Tensor
    value: torch.Tensor  # the critic's estimate when the action was taken


def stack_obs(observations: list[dict[str, np.ndarray]]) -> tuple[torch.Tensor, torch.Tensor]:
    scene = torch.from_numpy(np.stack([o["scene"] for o in observations]))
    tools = torch.from_numpy(np.stack([o["tools"] for o in observations]))
    return scene, tools


class PPOAgent:
    """Acts and learns; ``act`` samples placements, ``update`` runs PPO epochs on one batch."""

    def __init__(self, net: PolicyNet, config: PPOConfig | None = None):
        self.net = net
        self.config = config or PPOConfig()
        self.optimizer = torch.optim.Adam(net.parameters(), lr=self.config.learning_rate)

    @torch.no_grad()
    def act(
        self, observations: list[dict[str, np.ndarray]], generator: torch.Generator
    ) -> tuple[list[dict[str, Any]], torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Sample one action per observation in one forward pass (a bandit's observations do not
        depend on earlier actions, so a whole batch can be drawn first).

        Returns the env actions and, as tensors, the tools, the raw (unclipped) positions, the
        log-probabilities and the critic's values.
        """
        scene, tools = stack_obs(observations)
        pos_dist, tool_dist, value = self.net.distributions(scene, tools)
        tool = torch.multinomial(tool_dist.probs, 1, generator=generator).squeeze(-1)
        noise = torch.randn(pos_dist.mean.shape, generator=generator)
        position = pos_dist.mean + pos_dist.stddev * noise
        log_prob = tool_dist.log_prob(tool) + pos_dist.log_prob(position).sum(-1)  # type: ignore[no-untyped-call]
        clipped = position.clamp(0.0, 1.0).numpy().astype(np.float32)
        actions = [{"tool": int(k), "position": clipped[i]} for i, k in enumerate(tool.tolist())]
        return actions, tool, position, log_prob, value

    def update(self, batch: Batch, generator: torch.Generator) -> dict[str, float]:
        """PPO epochs over ``batch``; returns the mean losses, the approximate KL and the std."""
        cfg = self.config
        n = batch.reward.shape[0]
        stats = {"policy_loss": 0.0, "value_loss": 0.0, "entropy": 0.0, "approx_kl": 0.0}
        steps = 0
        # one-step episodes: the return is the reward, the advantage reward - V (normalised per
        # batch). The critic predicts reward / REWARD_SCALE so that its loss (rewards reach -10)
        # does not swamp the policy's gradient under the shared gradient-norm clip.
        target = batch.reward / REWARD_SCALE
        advantage = target - batch.value
        if n > 1:
            advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
        for _ in range(cfg.epochs):
            order = torch.randperm(n, generator=generator)
            for start in range(0, n, cfg.minibatch_size):
                idx = order[start : start + cfg.minibatch_size]
                pos_dist, tool_dist, value = self.net.distributions(batch.scene[idx], batch.tools[idx])
                log_prob = tool_dist.log_prob(batch.tool[idx]) + pos_dist.log_prob(batch.position[idx]).sum(-1)  # type: ignore[no-untyped-call]
                adv = advantage[idx]
                ratio = torch.exp(log_prob - batch.log_prob[idx])
                surrogate = torch.min(ratio * adv, torch.clamp(ratio, 1 - cfg.clip, 1 + cfg.clip) * adv)
                policy_loss = -surrogate.mean()
                value_loss = (value - target[idx]).pow(2).mean()
                entropy = (tool_dist.entropy() + pos_dist.entropy().sum(-1)).mean()  # type: ignore[no-untyped-call]
                loss = policy_loss + cfg.value_coef * value_loss - cfg.entropy_coef * entropy
                self.optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(self.net.parameters(), cfg.max_grad_norm)
                self.optimizer.step()
                stats["policy_loss"] += policy_loss.item()
                stats["value_loss"] += value_loss.item()
                stats["entropy"] += entropy.item()
                stats["approx_kl"] += (batch.log_prob[idx] - log_prob).mean().item()
                steps += 1
        out = {k: v / max(steps, 1) for k, v in stats.items()}
        out["position_std"] = self.net.log_std.exp().mean().item()
        return out
