"""The deep-RL baseline: a Gymnasium bandit environment over generated levels and PPO (extra ``rl``).

``raster`` needs only numpy and Pillow; ``env`` needs gymnasium, ``ppo`` and ``train`` torch.
"""

from __future__ import annotations

import importlib.util

MISSING_EXTRA = "the deep-RL baseline needs the optional extra 'rl' (torch, gymnasium): pip install -e '.[rl]'"


def available() -> bool:
    """Whether torch and gymnasium are installed."""
    return all(importlib.util.find_spec(m) is not None for m in ("torch", "gymnasium"))
