"""``vtlab rl train --template T --steps N``: train the PPO baseline on generated levels.

Without ``--levels-dir`` the levels are generated first (``--n-levels`` of them from the
template's base level in ``--base-levels``) and kept in ``OUT/levels``; ``OUT`` then receives
``training.csv``, ``training.png`` and ``policy.pt``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vtlab.cli import CommandError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("rl", help="the deep-RL baseline (PPO on generated levels)")
    inner = p.add_subparsers(dest="rl_command", metavar="SUBCOMMAND")
    inner.required = True
    t = inner.add_parser("train", help="train PPO on a template's generated levels; writes curves as CSV and PNG")
    t.add_argument("--template", required=True, help="Basic, Catapult, Shafts, Table_A or Table_B")
    t.add_argument("--steps", type=int, required=True, help="placements to train on (whole batches)")
    t.add_argument(
        "--levels-dir", type=Path, default=None, help="train on these generated levels instead of generating"
    )
    t.add_argument("--out", type=Path, default=None, help="output folder (default runs/rl/TEMPLATE-sSEED)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--n-levels", type=int, default=100, help="levels to generate when --levels-dir is not given")
    t.add_argument(
        "--base-levels", type=Path, default=Path("levels"), help="folder of the base levels (default levels)"
    )
    t.add_argument("--scene-size", type=int, default=84, help="scene image side in pixels (>= 36)")
    t.add_argument("--tool-size", type=int, default=32, help="tool image side in pixels (>= 16)")
    t.add_argument("--batch-size", type=int, default=128)
    t.add_argument("--lr", type=float, default=1e-5)
    t.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    t.set_defaults(func=run_train)


def run_train(args: argparse.Namespace) -> int:
    from analysis.rl import MISSING_EXTRA, available

    if not available():
        raise CommandError(MISSING_EXTRA)
    if args.steps < 1:
        raise CommandError(f"--steps must be at least 1, not {args.steps}")
    if args.scene_size < 36 or args.tool_size < 16:
        raise CommandError("--scene-size must be at least 36 and --tool-size at least 16 (the convolutions need room)")
    if args.batch_size < 2:
        raise CommandError(f"--batch-size must be at least 2, not {args.batch_size}")
    if not args.lr > 0:
        raise CommandError(f"--lr must be positive, not {args.lr}")
    from analysis.rl.runner import run

    try:
        rows = run(
            template=args.template,
            steps=args.steps,
            out=args.out or Path("runs") / "rl" / f"{args.template}-s{args.seed}",
            seed=args.seed,
            levels_dir=args.levels_dir,
            n_levels=args.n_levels,
            base_levels=args.base_levels,
            scene_size=args.scene_size,
            tool_size=args.tool_size,
            batch_size=args.batch_size,
            learning_rate=args.lr,
            threads=args.threads,
            log=print,
        )
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    first, last = rows[0], rows[-1]
    print(
        f"{args.template}: {last.steps} placements, mean reward {first.mean_reward:.2f} (first update) -> {last.mean_reward:.2f} (last)"
    )
    return 0
