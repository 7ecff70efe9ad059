"""SSR's "Remember" step: a Gaussian-process memory of rewards, queried by Expected Improvement.

One GP per tool maps a click (x, y) to the reward ``1 - dmin(action) / dmin(no action)`` (1 on
success). Both imagined outcomes (the mean of a proposal's noisy rollouts) and real outcomes go in;
a real outcome gets a smaller observation noise, so what actually happened outweighs what was
imagined at the same spot. The prior mean is 0: the reward of doing nothing useful.

Kernel hyper-parameters (amplitude, length scale) are re-optimised only when ``refit()`` is
called -- the agent does it once per real attempt -- and stay fixed in between, so adding an
imagined point costs a Cholesky of a few dozen points instead of an optimisation (3-6 ms instead
of 40-900 ms with scikit-learn; see the engineering notes of the model reference).

Expected Improvement (Jones, Schonlau & Welch 1998) is taken against the incumbent, the best
posterior mean at any remembered point (robust to the noise of imagined rewards).
"""

from __future__ import annotations

import threading
import warnings
from typing import Any

import numpy as np
from scipy.optimize import minimize
from scipy.stats import norm
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Kernel

from analysis.model.params import ModelParams

_WARNINGS_LOCK = threading.Lock()  # see GPMemory.refit

# L-BFGS iterations per hyper-parameter fit: two parameters converge in a handful; the cap keeps a
# badly conditioned fit from costing hundreds of milliseconds.
_MAX_ITER = 20


def _bounded_lbfgs(obj_func: Any, initial_theta: np.ndarray, bounds: np.ndarray) -> tuple[np.ndarray, float]:
    """scikit-learn's default optimiser (L-BFGS-B on the log marginal likelihood) with an iteration cap."""
    res = minimize(obj_func, initial_theta, method="L-BFGS-B", jac=True, bounds=bounds, options={"maxiter": _MAX_ITER})
    return res.x, float(res.fun)


class GPMemory:
    """Remembered (tool, x, y) -> reward, one Gaussian process per tool."""

    def __init__(self, n_tools: int, params: ModelParams):
        self.n_tools = n_tools
        self.params = params
        self._points: list[list[tuple[float, float]]] = [[] for _ in range(n_tools)]
        self._rewards: list[list[float]] = [[] for _ in range(n_tools)]
        self._noise: list[list[float]] = [[] for _ in range(n_tools)]
        start = ConstantKernel(params.gp_amplitude, params.gp_amplitude_bounds) * RBF(
            params.gp_length_scale, params.gp_length_bounds
        )
        self._kernels: list[Kernel] = [start for _ in range(n_tools)]
        self._models: dict[int, GaussianProcessRegressor] = {}
        self._fitted_size = [0] * n_tools  # points each tool had at its last hyper-parameter fit
        self.n_fits = 0  # hyper-parameter optimisations done (for tests and benchmarks)

    def __len__(self) -> int:
        return sum(len(r) for r in self._rewards)

    def copy(self) -> GPMemory:
        """An independent memory with the same points, hyper-parameters and fitted models."""
        other = GPMemory.__new__(GPMemory)
        other.n_tools = self.n_tools
        other.params = self.params
        other._points = [list(p) for p in self._points]
        other._rewards = [list(r) for r in self._rewards]
        other._noise = [list(s) for s in self._noise]
        other._kernels = list(self._kernels)
        other._models = dict(self._models)  # fitted models are replaced on change, never mutated
        other._fitted_size = list(self._fitted_size)
        other.n_fits = self.n_fits
        return other

    def add(self, tool: int, x: float, y: float, reward: float, *, real: bool) -> None:
        """Remember one outcome: an imagined mean reward, or a real one (``real=True``)."""
        t = int(tool)
        self._points[t].append((float(x), float(y)))
        self._rewards[t].append(float(reward))
        self._noise[t].append(self.params.noise_real if real else self.params.noise_imagined)
        self._models.pop(t, None)

    def refit(self) -> None:
        """Re-optimise each tool's kernel hyper-parameters on its points (maximum marginal likelihood)."""
        for t in range(self.n_tools):
            n = len(self._rewards[t])
            if n < 2 or n == self._fitted_size[t]:
                continue  # too little to fit, or nothing new since the last fit
            # hyper-parameters at a bound are expected with few points; not worth a warning.
            # catch_warnings swaps process-wide state, so threads (e.g. vtlab bots) take turns
            with _WARNINGS_LOCK, warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                gp = self._gp(t, self._kernels[t], optimise=True)
            self._kernels[t] = gp.kernel_
            self._models[t] = gp
            self._fitted_size[t] = n
            self.n_fits += 1

    def _gp(self, t: int, kernel: Kernel, optimise: bool) -> GaussianProcessRegressor:
        gp = GaussianProcessRegressor(
            kernel=kernel,
            alpha=np.asarray(self._noise[t]),
            optimizer=_bounded_lbfgs if optimise else None,
            normalize_y=False,
            random_state=0,  # only used for optimiser restarts, of which there are none
        )
        gp.fit(np.asarray(self._points[t]), np.asarray(self._rewards[t]))
        return gp

    def _model(self, t: int) -> GaussianProcessRegressor | None:
        if not self._rewards[t]:
            return None
        gp = self._models.get(t)
        if gp is None:
            gp = self._gp(t, self._kernels[t], optimise=False)
            self._models[t] = gp
        return gp

    def predict(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and standard deviation of the reward at each (tool, x, y) row."""
        actions = np.atleast_2d(np.asarray(actions, dtype=float))
        mean = np.zeros(len(actions))
        std = np.zeros(len(actions))
        tools = actions[:, 0].astype(int)
        for t in range(self.n_tools):
            rows = tools == t
            if not rows.any():
                continue
            gp = self._model(t)
            if gp is None:  # nothing remembered for this tool: the prior
                std[rows] = np.sqrt(self._kernels[t].diag(actions[rows][:1, 1:])[0])
                continue
            m, s = gp.predict(actions[rows, 1:], return_std=True)
            mean[rows] = m
            std[rows] = s
        return mean, std

    def incumbent(self) -> float:
        """The best posterior mean at a remembered point (0, doing nothing, when empty)."""
        best = 0.0
        for t in range(self.n_tools):
            gp = self._model(t)
            if gp is not None:
                best = max(best, float(np.max(gp.predict(np.asarray(self._points[t])))))
        return best

    def expected_improvement(self, actions: np.ndarray) -> np.ndarray:
        """EI of each action over the incumbent, with exploration margin ``ei_xi``."""
        mean, std = self.predict(actions)
        gain = mean - self.incumbent() - self.params.ei_xi
        std = np.maximum(std, 1e-12)
        z = gain / std
        return np.asarray(gain * norm.cdf(z) + std * norm.pdf(z))
