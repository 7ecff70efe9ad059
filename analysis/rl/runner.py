"""One training run from a template name: get the levels (generate or load), build the env, train.

Shared by ``vtlab rl train`` and ``benchmarks/rl_train.py``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import torch

from analysis.generators import generate, get_template
from analysis.rl.env import VirtualToolsEnv
from analysis.rl.ppo import PPOConfig
from analysis.rl.train import UpdateRow, train
from game.level import load_levels


def run(
    template: str,
    steps: int,
    out: str | Path,
    seed: int = 0,
    levels_dir: str | Path | None = None,
    n_levels: int = 100,
    base_levels: str | Path = "levels",
    scene_size: int = 84,
    tool_size: int = 32,
    batch_size: int = 128,
    learning_rate: float = 1e-5,
    threads: int = 1,
    log: Callable[[str], None] | None = None,
) -> list[UpdateRow]:
    """Train PPO on ``template``'s levels; see ``vtlab rl train --help`` for the arguments.

    Raises ValueError (unknown template, no levels) and LevelError (a bad level file).
    """
    say = log or (lambda _: None)
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    if levels_dir is not None:
        levels = list(load_levels(levels_dir).values())
        if not levels:
            raise ValueError(f"{levels_dir}: no level files found")
        say(f"{len(levels)} levels from {levels_dir}")
    else:
        t = get_template(template)
        levels, report = generate(t, t.load_bases(base_levels), n_levels, seed, out=outdir / "levels")
        say(f"generated {report.kept} {t.name} levels in {report.draws} draws into {outdir / 'levels'}")
        if not levels:
            raise ValueError(f"the {t.name} template produced no solvable level in {report.draws} draws")
    torch.set_num_threads(max(1, threads))
    config = PPOConfig(learning_rate=learning_rate, batch_size=batch_size, minibatch_size=min(32, batch_size))
    env = VirtualToolsEnv(levels, scene_size=scene_size, tool_size=tool_size)
    meta = {"template": template, "steps": steps, "seed": seed, "levels": [lv.id for lv in levels], "config": asdict(config),
            "scene_size": scene_size, "tool_size": tool_size}  # fmt: skip
    (outdir / "run.json").write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")

    def progress(row: UpdateRow) -> None:
        say(f"update {row.update:4d}  steps {row.steps:6d}  reward {row.mean_reward:6.2f}  solved {row.success_rate:.2f}"
            f"  illegal {row.illegal_rate:.2f}  {row.seconds:7.1f} s")  # fmt: skip

    title = f"PPO on {len(levels)} generated {template} levels"
    return train(env, steps, outdir, config, seed=seed, progress=progress, title=title)
