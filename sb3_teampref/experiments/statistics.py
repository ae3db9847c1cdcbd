"""The report's statistics: differences of means over seeds, their intervals, and the verdict rule.

An effect (:class:`Effect`, by :func:`compare_runs`) is a difference of means over seeds, with a
95% Welch t-interval for independent runs (:func:`welch_interval`), a paired t-interval for runs
paired by common random numbers (:func:`paired_interval`), or a one-sample t-interval against a
threshold (:func:`mean_interval`), and an exact permutation p-value over seeds
(:func:`permutation_p`, ``scipy.stats.permutation_test``). Verdicts follow one rule
(:func:`decide`). A share of a gap, ``(a - b) / (c - b)`` of three groups' means, gets Fieller's
interval (:func:`_share_interval`); a group pooling many runs over several envs, rliable's IQM with
a stratified-bootstrap CI (:func:`_iqm_ci`).

Nothing here reads a grid: the functions take arrays of values, one a run.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "ALPHA",
    "CONFIDENCE",
    "POOLED_IQM_MIN_RUNS",
    "Effect",
    "compare_runs",
    "decide",
    "mean_interval",
    "paired_interval",
    "permutation_p",
    "welch_interval",
]

#: Every interval's confidence level.
CONFIDENCE = 0.95
#: A verdict needs its exact one-sided permutation p at or below this (where the seeds allow it).
ALPHA = 0.05
#: rliable's IQM (with a stratified bootstrap) only for groups pooling at least this many runs
#: over two or more envs; a mean of 3 runs is called a mean.
POOLED_IQM_MIN_RUNS = 10
_BOOTSTRAP_REPS = 5000
#: How far above :data:`ALPHA` an exact p may lie and still count as at most ALPHA (float error).
_P_TOLERANCE = 1e-9


# ---------------------------------------------------------------------- intervals
def welch_interval(a, b, confidence: float = CONFIDENCE, axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """Welch's t-interval of ``mean(a) - mean(b)`` for independent samples, along ``axis``.

    Its coverage holds at small n for normal data (about 95% at 3 against 3, where the
    percentile bootstrap covers about 75-80%: ``tests/test_experiments.py`` simulates both).

    :param a: one group's values, a run each.
    :param b: the other group's.
    :param confidence: the interval's confidence level.
    :param axis: the axis of the runs.
    :return: the interval's low and high bounds.
    """
    from scipy import stats

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ci = stats.ttest_ind(a, b, equal_var=False, axis=axis).confidence_interval(confidence)
    return np.asarray(ci.low, dtype=float), np.asarray(ci.high, dtype=float)


def paired_interval(a, b, confidence: float = CONFIDENCE, axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """The paired t-interval of ``mean(a - b)``: pair ``i`` of ``a`` and ``b`` share their seed.

    :param a: one group's values, a run each.
    :param b: the other group's, in the same order of seeds.
    :param confidence: the interval's confidence level.
    :param axis: the axis of the runs.
    :return: the interval's low and high bounds.
    """
    from scipy import stats

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ci = stats.ttest_rel(a, b, axis=axis).confidence_interval(confidence)
    return np.asarray(ci.low, dtype=float), np.asarray(ci.high, dtype=float)


def mean_interval(x, confidence: float = CONFIDENCE, axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """The one-sample t-interval of ``mean(x)``.

    :param x: the values, a run each.
    :param confidence: the interval's confidence level.
    :param axis: the axis of the runs.
    :return: the interval's low and high bounds.
    """
    from scipy import stats

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ci = stats.ttest_1samp(x, 0.0, axis=axis).confidence_interval(confidence)
    return np.asarray(ci.low, dtype=float), np.asarray(ci.high, dtype=float)


def _mean_difference(x, y, axis=-1):
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


def permutation_p(a, b=None, *, paired: bool = False, alternative: str = "greater") -> float:
    """The exact permutation p-value of ``mean(a) - mean(b) > 0`` (``alternative="greater"``).

    Independent runs: over every relabelling of the runs between the two groups
    (``permutation_type="independent"``). Paired runs: over every swap within a pair
    (``"samples"``). One sample (``b`` is ``None``): over every sign flip of ``a``, against 0.
    Every permutation is enumerated (``n_resamples=inf``): no Monte Carlo error.

    :param a: one group's values, a run each.
    :param b: the other group's, or ``None`` for one sample against 0.
    :param paired: ``b[i]`` is the run of ``a[i]``'s seed.
    :param alternative: ``"greater"``, ``"less"`` or ``"two-sided"``.
    """
    from scipy import stats

    a = np.asarray(a, dtype=float)
    if b is None:
        data, statistic, kind = (a,), np.mean, "samples"
    else:
        data, statistic, kind = (a, np.asarray(b, dtype=float)), _mean_difference, "samples" if paired else "independent"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = stats.permutation_test(
            data, statistic, permutation_type=kind, vectorized=True, n_resamples=np.inf, alternative=alternative
        )
    return float(result.pvalue)


# ---------------------------------------------------------------------- effects and verdicts
@dataclass(frozen=True)
class Effect:
    """A difference of means over seeds, its 95% CI and its exact permutation p-values.

    ``design``: ``"Welch"`` (independent runs), ``"paired"`` (runs paired by seed) or
    ``"one-sample"`` (one group against ``offset``). ``effect``, ``low`` and ``high`` are
    ``mean(a) - mean(b)`` (one sample: ``mean(a) - offset``) and its CI; ``means`` the groups'
    means; ``n`` their run counts; ``p_greater`` and ``p_less`` the one-sided p-values of the
    effect being above and below 0; ``min_p`` the smallest one-sided p that these seeds allow.
    """

    effect: float
    low: float
    high: float
    means: tuple[float, ...]
    n: tuple[int, ...]
    design: str
    p_greater: float
    p_less: float
    min_p: float
    offset: float = 0.0

    @property
    def has_ci(self) -> bool:
        """Whether the CI is defined (at least 2 runs a group)."""
        return bool(np.isfinite(self.low) and np.isfinite(self.high))

    def to_dict(self) -> dict[str, Any]:
        """The effect as JSON-ready data (``ci95``: ``[low, high]``; ``offset`` where not 0)."""
        return {
            "effect": self.effect,
            "ci95": [self.low, self.high],
            "means": list(self.means),
            "n": list(self.n),
            "design": self.design,
            "p_greater": self.p_greater,
            "p_less": self.p_less,
            "min_p": self.min_p,
            **({"offset": self.offset} if self.offset else {}),
        }


def compare_runs(a, b=None, *, paired: bool = False, offset: float = 0.0) -> Effect:
    """``mean(a) - mean(b)`` over seeds (or ``mean(a) - offset`` when ``b`` is ``None``).

    :param a: one group's values, a run each.
    :param b: the other group's; with ``paired``, ``b[i]`` is the run of ``a[i]``'s seed.
    :param paired: the runs are paired by common random numbers
        (:func:`~sb3_teampref.experiments.results.runs_are_paired`).
    :param offset: a one-sample comparison's threshold.
    :return: the effect with its Welch, paired or one-sample 95% t-interval and exact
        permutation p-values (:func:`permutation_p`); NaN CI and p with fewer than 2 runs a group.
    """
    a = np.asarray(a, dtype=float)
    nan = float("nan")
    if b is None:
        x = a - offset
        effect, means, n, design = float(x.mean()), (float(a.mean()),), (len(a),), "one-sample"
        min_p = 0.5 ** len(a)
        if len(a) < 2:
            return Effect(effect, nan, nan, means, n, design, nan, nan, min_p, offset)
        low, high = mean_interval(x)
        p = [permutation_p(x, alternative=alt) for alt in ("greater", "less")]
        return Effect(effect, float(low), float(high), means, n, design, p[0], p[1], min_p, offset)
    b = np.asarray(b, dtype=float)
    if paired and len(a) != len(b):
        raise ValueError(f"paired runs need as many runs a group, got {len(a)} and {len(b)}")
    effect, means, n = float(a.mean() - b.mean()), (float(a.mean()), float(b.mean())), (len(a), len(b))
    design = "paired" if paired else "Welch"
    min_p = 0.5 ** len(a) if paired else 1 / math.comb(len(a) + len(b), len(a))
    if min(n) < 2:
        return Effect(effect, nan, nan, means, n, design, nan, nan, min_p)
    low, high = paired_interval(a, b) if paired else welch_interval(a, b)
    p = [permutation_p(a, b, paired=paired, alternative=alt) for alt in ("greater", "less")]
    return Effect(effect, float(low), float(high), means, n, design, p[0], p[1], min_p)


def decide(effect: Effect, up: str = "holds", down: str = "does not hold", flat: str = "inconclusive") -> tuple[str, bool]:
    """The verdict rule on an effect claimed to be above 0; returns ``(verdict, ci_only)``.

    ``up`` when the 95% CI lies above 0 and the exact one-sided p of "above" is at most
    :data:`ALPHA`; ``down`` when the CI lies below 0 and the p of "below" is at most
    :data:`ALPHA`; ``flat`` otherwise (and with fewer than 2 runs a group: no CI). Where the seeds
    cannot give a p that small at all (:attr:`Effect.min_p` above :data:`ALPHA`: 2 against 3
    independent runs, 3 or 4 paired seeds), the CI alone decides and ``ci_only`` is true.

    :param effect: the effect (:func:`compare_runs`).
    :param up: the verdict when it holds above 0.
    :param down: the verdict when it holds below 0.
    :param flat: the verdict otherwise.
    """
    if not effect.has_ci:
        return f"{flat} (one seed: no CI)" if min(effect.n) < 2 else f"{flat} (no CI)", False
    ci_only = effect.min_p > ALPHA + _P_TOLERANCE
    if effect.low > 0 and (ci_only or effect.p_greater <= ALPHA + _P_TOLERANCE):
        return up, ci_only
    if effect.high < 0 and (ci_only or effect.p_less <= ALPHA + _P_TOLERANCE):
        return down, ci_only
    return flat, False


# ---------------------------------------------------------------------- pooled IQM
def _matrix(per_env: dict[str, np.ndarray], envs: Sequence[str] | None = None) -> np.ndarray | None:
    """``(runs x tasks)`` for rliable: the envs asked for, truncated to their common seed count."""
    envs = [e for e in (envs or per_env) if e in per_env]
    if not envs:
        return None
    n = min(len(per_env[e]) for e in envs)
    if n == 0:
        return None
    return np.stack([per_env[e][:n] for e in envs], axis=1)


def _iqm_ci(matrices: dict[str, np.ndarray], seed: int = 0) -> dict[str, tuple[float, float, float]]:
    """IQM and its 95% stratified-bootstrap CI (rliable) of each ``(runs x tasks)`` matrix.

    Only for matrices pooling many runs (:data:`POOLED_IQM_MIN_RUNS`): with 3 runs a 25% trim
    removes nothing, and a percentile bootstrap over 3 runs covers far less than 95%.
    """
    from rliable import library as rly
    from rliable import metrics

    if not matrices:
        return {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # arch's random_state deprecation, inside rliable
        point, interval = rly.get_interval_estimates(
            matrices,
            lambda x: np.array([metrics.aggregate_iqm(x)]),
            reps=_BOOTSTRAP_REPS,
            random_state=np.random.RandomState(seed),
        )
    return {k: (float(point[k][0]), float(interval[k][0, 0]), float(interval[k][1, 0])) for k in matrices}


def _pools_enough(matrix: np.ndarray | None) -> bool:
    """Whether a ``(runs x tasks)`` matrix pools enough runs for an IQM (:data:`POOLED_IQM_MIN_RUNS`)."""
    return matrix is not None and matrix.shape[1] >= 2 and matrix.size >= POOLED_IQM_MIN_RUNS


# ---------------------------------------------------------------------- the share of a gap
def _share_interval(
    values: Mapping[str, np.ndarray],
    paired: Mapping[frozenset, bool],
    groups: Sequence[str],
    confidence: float = CONFIDENCE,
) -> tuple[float, float, float]:
    """``(top - bottom) / (full - bottom)`` of the means and its Fieller interval.

    ``groups`` names the three groups of ``values``, in the order ``(top, bottom, full)`` (the
    cloned human, random actions, full access). The interval is every share ``s`` that the
    contrast ``mean(top) - mean(bottom) - s (mean(full) - mean(bottom))`` does not reject at
    ``confidence`` in a t-test: its variance sums the groups' variances of the mean, with the
    covariance of the runs that are paired (``paired[frozenset((g, h))]``; one block a set of
    paired groups, which share their seeds), and its degrees of freedom are
    Welch-Satterthwaite's at the point estimate. It is bounded only where the denominator, full -
    bottom, stands apart from 0; otherwise it is unbounded (``-inf, inf``). NaN bounds with fewer
    than 2 runs a group.
    """
    from scipy import stats

    bc, rnd, full = (np.asarray(values[c], dtype=float) for c in groups)
    numerator, denominator = bc.mean() - rnd.mean(), full.mean() - rnd.mean()
    share = float(numerator / denominator) if denominator != 0 else float("nan")
    if min(len(bc), len(rnd), len(full)) < 2:
        return share, float("nan"), float("nan")
    blocks: list[list[int]] = []
    for i, condition in enumerate(groups):
        for block in blocks:
            if any(paired.get(frozenset((condition, groups[j])), False) for j in block):
                block.append(i)
                break
        else:
            blocks.append([i])
    columns = (bc, rnd, full)
    covariance = np.zeros((3, 3))
    for block in blocks:
        runs = np.atleast_2d(np.stack([columns[i] for i in block]))
        covariance[np.ix_(block, block)] = np.atleast_2d(np.cov(runs, ddof=1)) / runs.shape[1]
    u, v = np.array([1.0, -1.0, 0.0]), np.array([0.0, 1.0, -1.0])  # contrast(s) = (u + s v) . means

    def parts(s: float) -> list[tuple[float, int]]:
        w = u + (0.0 if not np.isfinite(s) else s) * v
        return [(float(w[b] @ covariance[np.ix_(b, b)] @ w[b]), len(columns[b[0]])) for b in blocks]

    variances = parts(share)
    total = sum(p for p, _ in variances)
    if total <= 0:
        return share, share, share
    dof = total**2 / sum(p**2 / (n - 1) for p, n in variances if p > 0)
    t2 = stats.t.ppf(0.5 + confidence / 2, dof) ** 2
    uu, uv, vv = u @ covariance @ u, u @ covariance @ v, v @ covariance @ v
    a2 = denominator**2 - t2 * vv
    a1 = -2 * (numerator * denominator + t2 * uv)
    a0 = numerator**2 - t2 * uu
    if a2 <= 0:
        return share, float("-inf"), float("inf")
    root = math.sqrt(max(a1**2 - 4 * a2 * a0, 0.0))
    return share, float((-a1 - root) / (2 * a2)), float((-a1 + root) / (2 * a2))
