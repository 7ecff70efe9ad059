"""PPO training on a set of levels: collect a batch of one-placement episodes, update, log, repeat.

Writes to ``out``: ``training.csv`` (one row per update: steps so far, mean reward of the batch,
success / illegal / no-effect shares, losses), ``training.png`` (reward per update) and
``policy.pt`` (the network's weights). Same seed, same run (torch and the env are seeded; CPU).
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch

from analysis.rl.env import ILLEGAL_REWARD, NO_EFFECT_REWARD, VirtualToolsEnv
from analysis.rl.ppo import Batch, PolicyNet, PPOAgent, PPOConfig, stack_obs


@dataclass
class UpdateRow:
    update: int
    steps: int
    mean_reward: float
    success_rate: float
    illegal_rate: float
    no_effect_rate: float
    policy_loss: float
    value_loss: float
    entropy: float
    approx_kl: float
    position_std: float
    seconds: float


CSV_NAME = "training.csv"
PNG_NAME = "training.png"


def collect(env: VirtualToolsEnv, agent: PPOAgent, n: int, generator: torch.Generator) -> tuple[Batch, list[float]]:
    """``n`` one-step episodes with the current policy.

    The levels are drawn first and the actions sampled in one forward pass; each episode is then
    replayed on its level (``reset(options={"level": i})`` draws nothing) and stepped.
    """
    observations, indices = [], []
    for _ in range(n):
        obs, _ = env.reset()
        observations.append(obs)
        indices.append(env.level_index)
    actions, tools, positions, log_probs, values = agent.act(observations, generator)
    rewards = []
    for i, action in zip(indices, actions, strict=True):
        env.reset(options={"level": i})
        rewards.append(float(env.step(action)[1]))
    scene, tool_images = stack_obs(observations)
    batch = Batch(
        scene=scene,
        tools=tool_images,
        tool=tools,
        position=positions,
        log_prob=log_probs,
        reward=torch.tensor(rewards, dtype=torch.float32),
        value=values,
    )
    return batch, rewards


def train(
    env: VirtualToolsEnv,
    steps: int,
    out: str | Path,
    config: PPOConfig | None = None,
    seed: int = 0,
    progress: Callable[[UpdateRow], None] | None = None,
    title: str = "PPO on generated levels",
) -> list[UpdateRow]:
    """Train for ``steps`` placements (rounded up to whole batches); write CSV, PNG and weights to ``out``."""
    if steps < 1:
        raise ValueError("steps must be at least 1")
    config = config or PPOConfig()
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    generator = torch.Generator().manual_seed(seed)
    net = PolicyNet(env.scene_size, env.tool_size, init_std=config.init_std)
    agent = PPOAgent(net, config)
    env.reset(seed=seed)  # seeds the env's level draws; later resets continue that stream
    rows: list[UpdateRow] = []
    done = 0
    start = time.perf_counter()
    csv_path = outdir / CSV_NAME
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow([f.name for f in fields(UpdateRow)])
        while done < steps:
            batch, rewards = collect(env, agent, config.batch_size, generator)
            done += len(rewards)
            stats = agent.update(batch, generator)
            r = np.asarray(rewards)
            row = UpdateRow(
                update=len(rows) + 1,
                steps=done,
                mean_reward=float(r.mean()),
                success_rate=float(np.mean(r == 0.0)),
                illegal_rate=float(np.mean(r == ILLEGAL_REWARD)),
                no_effect_rate=float(np.mean(r == NO_EFFECT_REWARD)),
                seconds=round(time.perf_counter() - start, 2),
                **stats,
            )
            rows.append(row)
            writer.writerow(list(asdict(row).values()))
            fh.flush()  # a long run can be watched while it goes
            if progress is not None:
                progress(row)
    torch.save(net.state_dict(), outdir / "policy.pt")
    plot(rows, outdir / PNG_NAME, title)
    return rows


def read_rows(path: str | Path) -> list[UpdateRow]:
    """The rows of a ``training.csv`` written by ``train`` (e.g. to re-plot a finished run)."""
    ints = {"update", "steps"}
    with Path(path).open(newline="", encoding="utf-8") as fh:
        return [
            UpdateRow(**{k: int(v) if k in ints else float(v) for k, v in row.items()})  # type: ignore[arg-type]
            for row in csv.DictReader(fh)
        ]


def plot(rows: list[UpdateRow], path: str | Path, title: str = "PPO on generated levels") -> None:
    """Reward per update (and its running mean over 10 updates) as a PNG, without a display."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r.steps for r in rows]
    reward = np.array([r.mean_reward for r in rows])
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax.plot(steps, reward, lw=0.8, alpha=0.5, label="batch mean")
    if len(reward) >= 10:
        smooth = np.convolve(reward, np.ones(10) / 10, mode="valid")
        ax.plot(steps[9:], smooth, lw=2, label="running mean (10 updates)")
    ax.set_ylabel("reward per placement")
    ax.set_ylim(-10.5, 0.5)
    ax.set_title(title)
    ax.legend(loc="lower right")
    ax2.plot(steps, [r.success_rate for r in rows], label="solved")
    ax2.plot(steps, [r.illegal_rate for r in rows], label="illegal")
    ax2.plot(steps, [r.no_effect_rate for r in rows], label="no effect or worse (-5)")
    ax2.set_xlabel("placements (environment steps)")
    ax2.set_ylabel("share of batch")
    ax2.set_ylim(-0.02, 1.02)
    ax2.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
