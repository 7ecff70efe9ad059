"""PPO: the paper's network (shapes, shared tool weights), a learning step that can fail, a tiny run."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from tests.analysis.gen_fixtures import push_level

torch = pytest.importorskip("torch", reason="the PPO baseline needs the optional extra 'rl' (torch)")
pytest.importorskip("gymnasium", reason="the PPO baseline needs the optional extra 'rl' (gymnasium)")

from analysis.rl.env import VirtualToolsEnv  # noqa: E402
from analysis.rl.ppo import Batch, PolicyNet, PPOAgent, PPOConfig  # noqa: E402
from analysis.rl.train import CSV_NAME, PNG_NAME, read_rows, train  # noqa: E402


@pytest.fixture(autouse=True, scope="module")
def _one_thread():  # type: ignore[no-untyped-def]
    # small nets on a shared 2-core CI machine: one thread is faster than contending for two
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _images(b: int, scene: int, tool: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return (
        torch.randint(0, 256, (b, scene, scene, 3), generator=g, dtype=torch.uint8),
        torch.randint(0, 256, (b, 3, tool, tool, 3), generator=g, dtype=torch.uint8),
    )


@pytest.mark.parametrize(("scene", "tool"), [(84, 32), (42, 16)])
def test_network_output_shapes(scene: int, tool: int) -> None:
    net = PolicyNet(scene, tool)
    mean, log_std, logits, value = net(*_images(5, scene, tool))
    assert mean.shape == (5, 2) and log_std.shape == (5, 2) and logits.shape == (5, 3) and value.shape == (5,)
    assert bool(((mean > 0) & (mean < 1)).all())


def test_the_networks_layers_are_the_papers() -> None:
    net = PolicyNet(84, 32)
    convs = [m for m in net.scene_net if isinstance(m, torch.nn.Conv2d)]
    assert [(c.out_channels, c.kernel_size, c.stride) for c in convs] == [
        (32, (8, 8), (4, 4)),
        (64, (4, 4), (2, 2)),
        (64, (3, 3), (1, 1)),
    ]
    assert len([m for m in net.tool_net if isinstance(m, torch.nn.Conv2d)]) == 3
    hidden = [m for m in net.position if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in hidden] == [100, 100, 2]
    assert net.scene_net(torch.zeros(1, 3, 84, 84)).shape[1] == 64 * 7 * 7  # the Atari 7x7x64 map


def test_tool_weights_are_shared_across_tools() -> None:
    net = PolicyNet(42, 16)
    scene, tools = _images(1, 42, 16)
    f = net.features(scene, tools)
    swapped = tools[:, [1, 0, 2]]
    g = net.features(scene, swapped)
    scene_dim = net.scene_net(torch.zeros(1, 3, 42, 42)).shape[1]
    per_tool = (f.shape[1] - scene_dim) // 3
    t_f = f[0, scene_dim:].reshape(3, per_tool)
    t_g = g[0, scene_dim:].reshape(3, per_tool)
    # one encoder for every tool: swapping two tool images swaps their features exactly
    assert torch.equal(t_f[0], t_g[1]) and torch.equal(t_f[1], t_g[0]) and torch.equal(t_f[2], t_g[2])
    assert torch.equal(f[0, :scene_dim], g[0, :scene_dim])


def test_ppo_update_moves_the_policy_towards_rewarded_actions() -> None:
    """A synthetic bandit: placements near (0.8, 0.8) with tool 2 pay 0, all others -5."""
    torch.manual_seed(0)
    net = PolicyNet(42, 16, init_std=0.3)
    agent = PPOAgent(net, PPOConfig(learning_rate=1e-3, batch_size=64, minibatch_size=64, epochs=4))
    gen = torch.Generator().manual_seed(1)
    scene, tools = _images(1, 42, 16)
    obs = [{"scene": scene[0].numpy(), "tools": tools[0].numpy()}] * 64
    goal = torch.tensor([0.8, 0.8])

    def quality() -> tuple[float, float]:
        with torch.no_grad():
            mean, _, logits, _ = net(scene, tools)
        return float((mean[0] - goal).norm()), float(torch.softmax(logits, -1)[0, 2])

    dist0, p0 = quality()
    for _ in range(12):
        _, tool, position, log_prob, value = agent.act(obs, gen)
        good = ((position - goal).norm(dim=1) < 0.3) & (tool == 2)
        reward = torch.where(good, 0.0, -5.0)
        batch = Batch(
            scene.expand(64, -1, -1, -1), tools.expand(64, -1, -1, -1, -1), tool, position, log_prob, reward, value
        )
        agent.update(batch, gen)
    dist1, p1 = quality()
    assert dist1 < dist0 - 0.1, (dist0, dist1)
    assert p1 > p0 + 0.1, (p0, p1)


def test_a_tiny_training_run_writes_its_curves(tmp_path: Path) -> None:
    env = VirtualToolsEnv([push_level("PushA"), push_level("PushB")], scene_size=42, tool_size=16)
    config = PPOConfig(batch_size=32, minibatch_size=16, epochs=2)
    rows = train(env, 96, tmp_path, config, seed=3)
    assert [r.steps for r in rows] == [32, 64, 96]
    with (tmp_path / CSV_NAME).open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 3 and table[0]["update"] == "1"
    rewards = np.array([float(r["mean_reward"]) for r in table])
    assert ((rewards >= -10) & (rewards <= 0)).all()
    assert (tmp_path / PNG_NAME).stat().st_size > 1000
    assert (tmp_path / "policy.pt").exists()
    assert read_rows(tmp_path / CSV_NAME) == rows  # the CSV holds the whole curve
    again = train(env, 32, tmp_path / "again", config, seed=3)
    assert again[0].mean_reward == rows[0].mean_reward  # same seed, same first batch


def test_vtlab_rl_train_runs_end_to_end(tmp_path: Path) -> None:
    from vtlab.cli import main

    levels = tmp_path / "levels"
    levels.mkdir()
    for name in ("PushA", "PushB"):
        (levels / f"{name}.json").write_text(push_level(name).model_dump_json(), encoding="utf-8")
    out = tmp_path / "out"
    code = main(["rl", "train", "--template", "Basic", "--steps", "32", "--levels-dir", str(levels), "--out", str(out),
                 "--scene-size", "42", "--tool-size", "16", "--batch-size", "16"])  # fmt: skip
    assert code == 0
    assert (out / CSV_NAME).exists() and (out / PNG_NAME).exists()
    assert main(["rl", "train", "--template", "Basic", "--steps", "0", "--out", str(out)]) == 2
