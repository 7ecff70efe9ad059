"""A density over placements estimated from model samples, evaluated at a person's placement.

The model's predictive distribution over the next placement is known only through samples
(tool index, x, y). Its density at an action is

    p(tool, x, y) = P(tool) * p(x, y | tool)

with P(tool) the share of samples using that tool, smoothed (add-``alpha``) so an unsampled tool
keeps a small probability, and p(x, y | tool) a Gaussian kernel density of that tool's samples mixed
with a uniform density over the scene (weight ``floor``), so that no placement is impossible and the
log-likelihood is always finite. The bandwidth follows Scott's rule per tool, never below
``min_bandwidth`` world units (model samples may coincide when the memory is confident).

The percentile of a person's placement is the share of model samples whose own (leave-one-out)
density is below the density of the person's placement (ties count half): 100 means the placement
sits where the model is most confident, 0 that it is less typical than every model sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DensitySettings:
    """How the density is estimated from samples."""

    alpha: float = 0.5  # add-alpha smoothing of the tool probabilities
    floor: float = 0.01  # weight of the uniform component over the scene
    min_bandwidth: float = 5.0  # world units
    bandwidth: float | None = None  # fixed bandwidth (world units) instead of Scott's rule

    def __post_init__(self) -> None:
        if not (self.alpha > 0 and 0 < self.floor < 1 and self.min_bandwidth > 0):
            raise ValueError("density settings need alpha > 0, 0 < floor < 1 and min_bandwidth > 0")
        if self.bandwidth is not None and not self.bandwidth > 0:
            raise ValueError("a fixed density bandwidth must be > 0")


DEFAULT_DENSITY = DensitySettings()


@dataclass(frozen=True)
class Score:
    """The model's density at one placement, and where that placement ranks among the samples."""

    log_lik: float
    percentile: float
    p_tool: float


class PlacementDensity:
    """The density estimated from an (n, 3) array of samples (tool index, x, y)."""

    def __init__(
        self, samples: np.ndarray, n_tools: int, world: tuple[float, float], settings: DensitySettings = DEFAULT_DENSITY
    ):
        s = np.atleast_2d(np.asarray(samples, dtype=float))
        if s.shape[1] != 3 or len(s) == 0:
            raise ValueError(f"samples must be a non-empty (n, 3) array of (tool, x, y), got shape {s.shape}")
        self.samples = s
        self.n_tools = n_tools
        self.area = float(world[0] * world[1])
        self.settings = settings
        self.tools = s[:, 0].astype(int)
        self.counts = np.bincount(self.tools, minlength=n_tools).astype(float)
        self.points = [s[self.tools == t, 1:] for t in range(n_tools)]
        self.bandwidths = [self._bandwidth(p) for p in self.points]

    def _bandwidth(self, pts: np.ndarray) -> float:
        cfg = self.settings
        if cfg.bandwidth is not None:
            return cfg.bandwidth
        if len(pts) < 2:
            return cfg.min_bandwidth
        spread = float(np.mean(pts.std(axis=0, ddof=1)))
        return float(max(cfg.min_bandwidth, spread * len(pts) ** (-1 / 6)))  # Scott's rule for d = 2

    def _p_tool(self, tool: int, leave_out: bool = False) -> float:
        a = self.settings.alpha
        n = len(self.samples) - (1 if leave_out else 0)
        return float((self.counts[tool] - (1 if leave_out else 0) + a) / (n + a * self.n_tools))

    def _xy_density(self, tool: int, xy: np.ndarray, leave_out: bool = False) -> np.ndarray:
        """p(x, y | tool) at each row of ``xy``; leave_out drops each row's own kernel (xy = the samples)."""
        pts = self.points[tool]
        floor = self.settings.floor / self.area
        n = len(pts) - (1 if leave_out else 0)
        if n <= 0:
            return np.full(len(xy), 1.0 / self.area)
        h = self.bandwidths[tool]
        d2 = ((xy[:, None, :] - pts[None, :, :]) ** 2).sum(axis=-1)
        k = np.exp(-0.5 * d2 / h**2) / (2 * math.pi * h**2)
        total = k.sum(axis=1) - (1.0 / (2 * math.pi * h**2) if leave_out else 0.0)
        return np.asarray((1 - self.settings.floor) * total / n + floor)

    def log_density(self, tool: int, x: float, y: float) -> float:
        """log p(tool, x, y); finite for any tool index in range and any point."""
        if not 0 <= tool < self.n_tools:
            raise ValueError(f"tool index {tool} out of range 0..{self.n_tools - 1}")
        dens = self._xy_density(tool, np.array([[x, y]], dtype=float))[0]
        return math.log(self._p_tool(tool)) + math.log(dens)

    def sample_log_densities(self) -> np.ndarray:
        """Each sample's leave-one-out log density (how typical it is among the others)."""
        out = np.empty(len(self.samples))
        for t in range(self.n_tools):
            rows = self.tools == t
            if rows.any():
                dens = self._xy_density(t, self.samples[rows, 1:], leave_out=True)
                out[rows] = math.log(self._p_tool(t, leave_out=True)) + np.log(dens)
        return out

    def score(self, tool: int, x: float, y: float) -> Score:
        """Log-likelihood and percentile (0-100) of the placement (tool index, x, y)."""
        ll = self.log_density(tool, x, y)
        if len(self.samples) < 2:
            pct = 50.0  # one sample ranks nothing
        else:
            others = self.sample_log_densities()
            pct = 100.0 * (float(np.sum(others < ll)) + 0.5 * float(np.sum(others == ll))) / len(others)
        return Score(ll, pct, self._p_tool(tool))
