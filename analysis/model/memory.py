"""SSR's "Remember" step: a Gaussian-process memory of rewards, queried by Expected Improvement.

One GP per tool maps a click (x, y) to a value in [0, 1]: the reward ``1 - dmin(action) / dmin(no
action)`` bounded below by 0 (a placement that makes things worse is as useless as none, and an
unbounded reward of -11 on a level with a small no-action distance would dominate the fit), 1 on
success. Both imagined outcomes (the mean of a proposal's noisy rollouts) and real outcomes go in;
a real outcome gets a smaller observation noise, so what actually happened outweighs what was
imagined at the same spot. A real *failure* enters at ``real_failure_discount`` times its reward
(``real_value``): however close it came, it did not solve the level, so its neighbourhood for that
tool is worth less than the imagined rollouts there said -- without this a near miss scoring 0.93
became EI's incumbent and the model repeated it. The prior mean is 0: the value of doing nothing.

Experience also corrects imagination: each real outcome leaves a *residual*, its value minus what
the memory expected there just before, and ``correction(action)`` spreads the residuals of a tool's
real outcomes over their neighbourhood (full at the spot, fading over ``failure_reach`` units).
The agent adds it to a proposal's imagined estimate before deciding to act, so a spot next to a
real failure is not acted on again just because the noisy rollouts there look good, while far
from every real outcome the estimate stands as imagined.

Kernel hyper-parameters (amplitude, length scale) are re-optimised only when ``refit()`` is
called -- the agent does it once per real attempt -- and stay fixed in between, so adding an
imagined point costs a Cholesky of a few dozen points instead of an optimisation (3-6 ms instead
of 40-900 ms with scikit-learn; see the engineering notes of the model reference).

Expected Improvement (Jones, Schonlau & Welch 1998) works on what the memory *knows*
(``known_values``): the posterior mean plus that correction, so the search, not only the act rule,
turns away from a near miss that really failed. It is taken against the incumbent, the best known
value at any remembered point (robust to the noise of imagined rewards).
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
from analysis.model.tool_preference import ToolPreference

# scikit-learn swaps the process-wide warning filters inside its own calls (check_array's
# catch_warnings), and so does GPMemory.refit: in threads (vtlab bots) one call's exit can restore
# filters another is still using. Every scikit-learn call of this module takes this lock.
_SKLEARN_LOCK = threading.RLock()

# L-BFGS iterations per hyper-parameter fit: two parameters converge in a handful; the cap keeps a
# badly conditioned fit from costing hundreds of milliseconds.
_MAX_ITER = 20


def _bounded_lbfgs(obj_func: Any, initial_theta: np.ndarray, bounds: np.ndarray) -> tuple[np.ndarray, float]:
    """scikit-learn's default optimiser (L-BFGS-B on the log marginal likelihood) with an iteration cap."""
    res = minimize(obj_func, initial_theta, method="L-BFGS-B", jac=True, bounds=bounds, options={"maxiter": _MAX_ITER})
    return res.x, float(res.fun)


def bounded_reward(reward: float | None) -> float:
    """A reward on the memory's scale [0, 1] (None, an illegal or unscored run, is 0)."""
    if reward is None or not np.isfinite(reward):
        return 0.0
    return float(min(1.0, max(0.0, reward)))


def real_value(reward: float | None, solved: bool, discount: float) -> float:
    """What a real outcome is worth in the memory: 1 if it solved the level, else its discounted reward."""
    return 1.0 if solved else discount * bounded_reward(reward)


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
        # per tool: the fitted model and its posterior mean at each remembered point (valid while that model is)
        self._point_means: dict[int, tuple[GaussianProcessRegressor, np.ndarray]] = {}
        self._fitted_size = [0] * n_tools  # points each tool had at its last hyper-parameter fit
        self._real_points: list[list[tuple[float, float]]] = [[] for _ in range(n_tools)]
        self._residuals: list[list[float]] = [[] for _ in range(n_tools)]
        self.tool_weights = ToolPreference(n_tools)  # which tool a fresh look tries (sample_tool)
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
        other._point_means = dict(self._point_means)  # likewise
        other._fitted_size = list(self._fitted_size)
        other._real_points = [list(p) for p in self._real_points]
        other._residuals = [list(r) for r in self._residuals]
        other.tool_weights = self.tool_weights.copy()
        other.n_fits = self.n_fits
        return other

    def add(
        self,
        tool: int,
        x: float,
        y: float,
        reward: float,
        *,
        real: bool,
        expected: float | None = None,
        solved: bool = False,
    ) -> None:
        """Remember one value in [0, 1]: an imagined mean reward, or a real outcome's ``real_value``.

        For a real outcome, ``expected`` is what imagination said of that very action (its mean
        rollout reward) when the model imagined it; otherwise the posterior mean stands in. The
        difference is what experience teaches (``correction``). It is measured against imagination,
        not against the posterior alone: with a few low values a tool's fitted amplitude runs to its
        lower bound, the posterior then shrinks a 0.94 near miss towards 0 (to 0.3 on Catapult), and
        the real failure's 0.75 would look better than expected and *raise* its neighbourhood. A
        failure (``solved`` false) never raises it: its residual is at most 0, even when its value is
        1 (the goal touched but not held, at a discount of 1).
        """
        t = int(tool)
        if real:  # what experience adds to what the memory expected here (see correction)
            base = self.value(np.array([t, x, y], dtype=float)) if expected is None else float(expected)
            residual = float(reward) - base
            self._residuals[t].append(residual if solved else min(0.0, residual))
            self._real_points[t].append((float(x), float(y)))
        self._points[t].append((float(x), float(y)))
        self._rewards[t].append(float(reward))
        self._noise[t].append(self.params.noise_real if real else self.params.noise_imagined)
        self._models.pop(t, None)
        if self.params.tool_lr > 0:
            self.tool_weights.update(t, float(reward), self.params.tool_lr)

    def learns_tools(self) -> bool:
        """Whether fresh looks draw their tool from ``tool_weights`` (``tool_lr`` > 0) rather than uniformly."""
        return self.params.tool_lr > 0 and len(self) > 0

    def sample_tool(self, rng: np.random.Generator) -> int:
        """The tool of a fresh look: drawn from the weights every remembered value has taught."""
        return self.tool_weights.sample(rng)

    def refit(self) -> None:
        """Re-optimise each tool's kernel hyper-parameters on its points (maximum marginal likelihood)."""
        for t in range(self.n_tools):
            n = len(self._rewards[t])
            if n < 2 or n == self._fitted_size[t]:
                continue  # too little to fit, or nothing new since the last fit
            # hyper-parameters at a bound are expected with few points; not worth a warning.
            # catch_warnings swaps process-wide state, so threads (e.g. vtlab bots) take turns (_SKLEARN_LOCK)
            with _SKLEARN_LOCK, warnings.catch_warnings():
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
        with _SKLEARN_LOCK:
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
            with _SKLEARN_LOCK:
                m, s = gp.predict(actions[rows, 1:], return_std=True)
            mean[rows] = m
            std[rows] = s
        return mean, std

    def value(self, action: np.ndarray) -> float:
        """The posterior mean at one action: what everything remembered says it is worth."""
        return float(self.predict(np.asarray(action, dtype=float).reshape(1, 3))[0][0])

    def local_candidates(self, n: int, rng: np.random.Generator, top: int = 3) -> np.ndarray:
        """``n`` actions around the ``top`` remembered points of highest value (same tool).

        Expected Improvement over prior samples alone rarely lands within a few units of a promising
        spot; these candidates let it refine one (Bayesian optimisation's usual local candidates).
        The value is the posterior mean corrected by the real outcomes nearby (``known_values``), so a
        near miss that really failed is not where the refinement goes. The spread is half the tool's
        fitted length scale: the distance over which the memory expects the value to change.
        """
        if n <= 0 or len(self) == 0:
            return np.empty((0, 3))
        remembered, value = self._remembered()
        best = remembered[np.argsort(-value, kind="stable")[:top]]
        out = best[rng.integers(0, len(best), size=n)].copy()
        spread = np.array([0.5 * float(self._kernels[int(t)].k2.length_scale) for t in out[:, 0]])
        out[:, 1:] += rng.normal(0.0, 1.0, size=(n, 2)) * spread[:, None]
        return out

    def remembered(self) -> np.ndarray:
        """Every remembered (tool, x, y), imagined or real, as an (n, 3) array."""
        return np.array([(t, x, y) for t in range(self.n_tools) for x, y in self._points[t]], dtype=float).reshape(
            -1, 3
        )

    def _remembered(self) -> tuple[np.ndarray, np.ndarray]:
        """Every remembered (tool, x, y) and what the memory knows it is worth there (``known_values``)."""
        remembered = self.remembered()
        mean = np.concatenate([np.empty(0)] + [self.point_means(t) for t in range(self.n_tools)])
        return remembered, mean + self.correction(remembered)

    def known_values(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the memory knows each (tool, x, y) row is worth, and how unsure it is: the GP's
        posterior mean plus the correction real outcomes nearby teach (``correction``), and its
        standard deviation. The posterior alone stays high around a near miss that really failed,
        because the imagined rollouts around it (several, each a near miss) outweigh the one real
        outcome; the correction is what makes that neighbourhood worth little to the search too."""
        mean, std = self.predict(actions)
        return mean + self.correction(actions), std

    def correction(self, actions: np.ndarray) -> np.ndarray:
        """What real outcomes teach at each (tool, x, y) row, on the reward scale (0 far from all of them).

        The residuals of a tool's real outcomes, interpolated with a Gaussian correlation of length
        ``failure_reach`` (1 at a real point, fading over that many units) and a little jitter, so
        that two nearby outcomes share their weight instead of adding up. The reach is fixed rather
        than the GP's fitted length scale: with a few flat rewards that fit runs to its bound (300
        units) and one failure would then condemn the tool everywhere.
        """
        actions = np.atleast_2d(np.asarray(actions, dtype=float))
        out = np.zeros(len(actions))
        tools = actions[:, 0].astype(int)
        for t in range(self.n_tools):
            rows = tools == t
            if not self._residuals[t] or not rows.any():
                continue
            length = self.params.failure_reach
            real = np.asarray(self._real_points[t])
            corr = np.exp(-0.5 * ((real[:, None, :] - real[None, :, :]) ** 2).sum(-1) / length**2)
            jitter = self.params.noise_real / max(float(self._kernels[t].k1.constant_value), 1e-9)
            weights = np.linalg.solve(corr + jitter * np.eye(len(real)), np.asarray(self._residuals[t]))
            near = np.exp(-0.5 * ((actions[rows, None, 1:] - real[None, :, :]) ** 2).sum(-1) / length**2)
            out[rows] = near @ weights
        return out

    def point_means(self, t: int) -> np.ndarray:
        """The posterior mean at each remembered point of tool ``t`` (computed once per fitted model)."""
        gp = self._model(t)
        if gp is None:
            return np.empty(0)
        cached = self._point_means.get(t)
        if cached is None or cached[0] is not gp:
            with _SKLEARN_LOCK:
                cached = (gp, np.asarray(gp.predict(np.asarray(self._points[t]))))
            self._point_means[t] = cached
        return cached[1]

    def incumbent(self) -> float:
        """The best known value (``known_values``) at a remembered point (0, doing nothing, when empty)."""
        if len(self) == 0:
            return 0.0
        return max(0.0, float(self._remembered()[1].max()))

    def expected_improvement(self, actions: np.ndarray) -> np.ndarray:
        """EI of each action's known value (``known_values``) over the incumbent, with exploration margin
        ``ei_xi``: the search avoids what real outcomes condemned, not only what imagination did."""
        mean, std = self.known_values(actions)
        gain = mean - self.incumbent() - self.params.ei_xi
        std = np.maximum(std, 1e-12)
        z = gain / std
        return np.asarray(gain * norm.cdf(z) + std * norm.pdf(z))
