"""Model-human statistics: per-level values, RMSE and Pearson r across levels, bootstrap intervals,
the ablation table and AUCCESS (ssr-model.md §3).

The bootstrap resamples participants and model runs with replacement *within each level*, recomputes
the level values and then the across-level statistic; intervals are the 2.5 / 97.5 percentiles.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from analysis.attempts import MAX_ATTEMPTS
from analysis.compare.outcomes import Outcomes

MEASURES = ("attempts", "accuracy", "accuracy10", "accuracy_reported")
AUCCESS_K = 100


def level_value(o: Outcomes, measure: str) -> float:
    """One level's value of ``measure`` (mean attempts, accuracy, solved within 10, or accuracy by
    people's own record, SuccessTrial)."""
    if measure == "attempts":
        return o.mean_attempts
    if measure == "accuracy":
        return o.accuracy
    if measure == "accuracy10":
        return o.accuracy_within
    if measure == "accuracy_reported":
        return o.accuracy_reported
    raise ValueError(f"unknown measure {measure!r}; use one of {', '.join(MEASURES)}")


def _per_player(o: Outcomes, measure: str) -> np.ndarray:
    if measure == "attempts":
        return o.attempts
    if measure == "accuracy":
        return o.solved.astype(float)
    if measure == "accuracy10":
        return (o.solved_at <= MAX_ATTEMPTS).astype(float)
    if measure == "accuracy_reported":
        return o.solved_reported.astype(float)
    raise ValueError(f"unknown measure {measure!r}; use one of {', '.join(MEASURES)}")


def rmse(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Root mean squared difference along the last axis (across levels)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.asarray(np.sqrt(np.mean((a - b) ** 2, axis=-1)))


def pearson(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pearson r along the last axis; NaN where either side has no variance or fewer than 2 levels."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape[-1] < 2:
        return np.full(a.shape[:-1], np.nan)
    da = a - a.mean(axis=-1, keepdims=True)
    db = b - b.mean(axis=-1, keepdims=True)
    va, vb = (da**2).sum(axis=-1), (db**2).sum(axis=-1)
    num = (da * db).sum(axis=-1)
    # a side with no variance (up to rounding of the mean) has no correlation: NaN, not a warning
    ok = (va > 1e-20 * (a**2).sum(axis=-1) + 1e-300) & (vb > 1e-20 * (b**2).sum(axis=-1) + 1e-300)
    denom = np.sqrt(np.where(ok, va * vb, 1.0))
    return np.asarray(np.where(ok, num / denom, np.nan))


def resample_levels(
    groups: Mapping[str, Outcomes], levels: list[str], measure: str, reps: int, rng: np.random.Generator
) -> np.ndarray:
    """Bootstrap level values: shape (reps, len(levels)), players resampled within each level."""
    out = np.empty((reps, len(levels)))
    for j, level in enumerate(levels):
        values = _per_player(groups[level], measure)
        idx = rng.integers(0, len(values), size=(reps, len(values)))
        out[:, j] = values[idx].mean(axis=1)
    return out


@dataclass(frozen=True)
class Estimate:
    """A point estimate with its 95 % bootstrap interval (NaN when undefined)."""

    value: float
    low: float
    high: float

    def fmt(self, digits: int = 2) -> str:
        if not np.isfinite(self.value):
            return "n/a"
        if not (np.isfinite(self.low) and np.isfinite(self.high)):
            return f"{self.value:.{digits}f}"
        return f"{self.value:.{digits}f} [{self.low:.{digits}f}, {self.high:.{digits}f}]"


def _interval(point: float, samples: np.ndarray) -> Estimate:
    finite = samples[np.isfinite(samples)]
    # an undefined estimate (e.g. r of a constant side) gets no interval, whatever the resamples say
    if finite.size == 0 or not np.isfinite(point):
        return Estimate(float(point), float("nan"), float("nan"))
    lo, hi = np.percentile(finite, [2.5, 97.5])
    return Estimate(float(point), float(lo), float(hi))


@dataclass
class Comparison:
    """One model variant against people on the levels both played."""

    variant: str
    levels: list[str]
    human: dict[str, np.ndarray]  # measure -> level values
    model: dict[str, np.ndarray]
    rmse: dict[str, Estimate] = field(default_factory=dict)
    r: dict[str, Estimate] = field(default_factory=dict)
    mean_attempts: Estimate | None = None
    human_mean_attempts: Estimate | None = None
    auccess: float = float("nan")
    human_auccess: float = float("nan")
    human_level_ci: dict[str, np.ndarray] = field(default_factory=dict)  # measure -> (2, levels)
    model_level_ci: dict[str, np.ndarray] = field(default_factory=dict)


def common_levels(human: Mapping[str, Outcomes], model: Mapping[str, Outcomes]) -> list[str]:
    """Levels with at least one participant and one model run, sorted by name."""
    return sorted(set(human) & set(model))


def compare(
    human: Mapping[str, Outcomes],
    model: Mapping[str, Outcomes],
    variant: str = "model",
    *,
    reps: int = 1000,
    seed: int = 0,
) -> Comparison:
    """RMSE and Pearson r across levels for every measure, with 95 % bootstrap intervals.

    The same ``seed`` gives the same intervals. Human resamples depend only on the seed, so
    several variants compared with one seed share them.
    """
    levels = common_levels(human, model)
    cmp = Comparison(
        variant,
        levels,
        human={m: np.array([level_value(human[lv], m) for lv in levels]) for m in MEASURES},
        model={m: np.array([level_value(model[lv], m) for lv in levels]) for m in MEASURES},
    )
    if not levels:
        return cmp
    # separate streams, so human resamples do not depend on how many model runs there are
    h_seq, m_seq = np.random.SeedSequence(seed).spawn(2)
    h_rng, m_rng = np.random.default_rng(h_seq), np.random.default_rng(m_seq)
    for m in MEASURES:
        hb = resample_levels(human, levels, m, reps, h_rng) if reps > 0 else np.empty((0, len(levels)))
        mb = resample_levels(model, levels, m, reps, m_rng) if reps > 0 else np.empty((0, len(levels)))
        h, mo = cmp.human[m], cmp.model[m]
        cmp.rmse[m] = _interval(float(rmse(h, mo)), rmse(hb, mb))
        cmp.r[m] = _interval(float(pearson(h, mo)), pearson(hb, mb))
        cmp.human_level_ci[m] = (
            np.percentile(hb, [2.5, 97.5], axis=0) if reps > 0 else np.full((2, len(levels)), np.nan)
        )
        cmp.model_level_ci[m] = (
            np.percentile(mb, [2.5, 97.5], axis=0) if reps > 0 else np.full((2, len(levels)), np.nan)
        )
        if m == "attempts":
            cmp.mean_attempts = _interval(float(mo.mean()), mb.mean(axis=1))
            cmp.human_mean_attempts = _interval(float(h.mean()), hb.mean(axis=1))
    cmp.auccess = mean_auccess(model, levels)
    cmp.human_auccess = mean_auccess(human, levels)
    return cmp


@dataclass(frozen=True)
class Difference:
    """How model ``other`` compares with model ``base`` against the same people: ``other`` minus ``base``
    for RMSE and r of every measure (a negative RMSE difference and a positive r difference favour
    ``other``), on the levels the people and both models played."""

    base: str
    other: str
    levels: list[str]
    rmse: dict[str, Estimate]
    r: dict[str, Estimate]


def compare_difference(
    human: Mapping[str, Outcomes],
    base: Mapping[str, Outcomes],
    other: Mapping[str, Outcomes],
    names: tuple[str, str] = ("base", "other"),
    *,
    reps: int = 1000,
    seed: int = 0,
) -> Difference:
    """The difference between two models' fits to the same people, with a paired 95 % bootstrap interval.

    Each repetition resamples the participants once and both models' runs within each level, and
    takes the difference of the two statistics on that one human resample. The people's sampling
    error enters once, not once for each model as when two separate intervals are set side by side;
    it does not vanish (whether a change brings a model closer to people depends on where people's
    true values lie), but an interval that excludes 0 says these people and runs tell the two
    models apart, where two overlapping intervals say nothing either way.
    """
    levels = sorted(set(human) & set(base) & set(other))
    rmses: dict[str, Estimate] = {}
    rs: dict[str, Estimate] = {}
    h_rng, a_rng, b_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
    for m in MEASURES if levels else ():
        h, a, b = (np.array([level_value(g[lv], m) for lv in levels]) for g in (human, base, other))
        hb, ab, bb = (resample_levels(g, levels, m, reps, rng) for g, rng in ((human, h_rng), (base, a_rng), (other, b_rng)))
        rmses[m] = _interval(float(rmse(h, b) - rmse(h, a)), rmse(hb, bb) - rmse(hb, ab))
        rs[m] = _interval(float(pearson(h, b) - pearson(h, a)), pearson(hb, bb) - pearson(hb, ab))
    return Difference(names[0], names[1], levels, rmses, rs)


def solved_curve(o: Outcomes, k_max: int = MAX_ATTEMPTS) -> np.ndarray:
    """Share solved within k placements for k = 1..k_max."""
    return np.array([o.solved_within(k) for k in range(1, k_max + 1)])


def mean_curve(groups: Mapping[str, Outcomes], levels: list[str], k_max: int = MAX_ATTEMPTS) -> np.ndarray:
    """The cumulative solution curve averaged over levels (each level weighs the same)."""
    if not levels:
        return np.full(k_max, np.nan)
    return np.asarray(np.mean([solved_curve(groups[lv], k_max) for lv in levels], axis=0))


def auccess(o: Outcomes, k_max: int = AUCCESS_K) -> float:
    """PHYRE's AUCCESS: sum_k w_k s_k / sum_k w_k, w_k = log(k+1) - log(k), s_k = solved within k."""
    k = np.arange(1, k_max + 1)
    w = np.log(k + 1) - np.log(k)
    s = np.array([o.solved_within(int(i)) for i in k])
    return float((w * s).sum() / w.sum())


def mean_auccess(groups: Mapping[str, Outcomes], levels: list[str]) -> float:
    """AUCCESS averaged over levels (NaN without levels)."""
    return float(np.mean([auccess(groups[lv]) for lv in levels])) if levels else float("nan")


ABLATION_COLUMNS = (
    "variant",
    "levels",
    "mean_attempts",
    "rmse_attempts",
    "r_attempts",
    "r_accuracy",
    "rmse_accuracy",
    "r_accuracy10",
    "r_accuracy_reported",
    "auccess",
)


def ablation_rows(comparisons: list[Comparison]) -> list[dict[str, object]]:
    """The paper's table (average placements, RMSE of placements against people, accuracy correlation)
    plus extras, one dict per variant, the people's row first; each Estimate as value/low/high.
    """
    rows: list[dict[str, object]] = []
    if comparisons and comparisons[0].human_mean_attempts is not None:
        c0 = comparisons[0]
        rows.append(
            {
                "variant": "Human",
                "levels": len(c0.levels),
                "mean_attempts": c0.human_mean_attempts,
                "auccess": c0.human_auccess,
            }
        )
    for c in comparisons:
        rows.append(
            {
                "variant": c.variant,
                "levels": len(c.levels),
                "mean_attempts": c.mean_attempts,
                "rmse_attempts": c.rmse.get("attempts"),
                "r_attempts": c.r.get("attempts"),
                "r_accuracy": c.r.get("accuracy"),
                "rmse_accuracy": c.rmse.get("accuracy"),
                "r_accuracy10": c.r.get("accuracy10"),
                "r_accuracy_reported": c.r.get("accuracy_reported"),
                "auccess": c.auccess,
            }
        )
    return rows
