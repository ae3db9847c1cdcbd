"""The report of a grid: one tidy table, the paper's figures, an aggregate, and claims.

:func:`write_report` reads every cell's ``evaluations.json`` under the output folder and writes

* ``results.csv``: one row per cell and evaluation (:data:`RESULT_COLUMNS`, and ``finished``);
* ``figure4.png/.pdf``: a row per env; columns (a) flexible vs specified, (b) no access,
  (c) partial access (each against specified, dotted); a line per method, mean +/- std over
  seeds; SB3 SAC on the true reward in grey where the grid has it; dash-dotted, where the cells
  recorded it, the team as it trains (``training_return_mean``: the training episodes, with the
  human who acted);
* ``figure5.png/.pdf``: a panel per env, the methods under Specified Orchestration (where it has
  more than one curve);
* ``aggregate.png/.pdf``: the normalised score of each method and condition (each cell's mean
  over its last :data:`LATE_EVALUATIONS` evaluations): the mean and its 95% t-interval, or
  rliable's IQM with a stratified-bootstrap CI where a group pools at least
  :data:`POOLED_IQM_MIN_RUNS` runs over two or more envs;
* ``claims.md``: per claim of the paper, its rule, two verdicts (with the real human, the
  evaluation; as the team trained, the paper's curves), each on one pre-registered reading (each
  cell's mean over its last :data:`LATE_EVALUATIONS` evaluations) with the final evaluation and
  the area under the curve beside it; and, where the grid has ``partial_access_bc`` with
  ``partial_access`` and ``specified``, the share of the gap that the behaviour-cloned human
  closes (:func:`bc_gap_closed`, beyond the paper), also as ``human_model_gap.json``;
* where the grid has both references, ``sac`` and ``fastsac``: whether FastSAC learns as SB3's
  SAC does (:func:`reference_agreement`, in ``claims.md`` and ``references.png/.pdf``).
* where the grid has more than one method under Specified Orchestration: each method's final
  returns per seed, its means, its cost, and its difference to the grid's first method
  (:func:`method_comparison`, in ``claims.md`` and ``methods.json``).

Statistics (:func:`compare_runs`): an effect is a difference of means over seeds, with a 95%
Welch t-interval for independent runs, a paired t-interval for runs paired by common random
numbers (:func:`runs_are_paired`, checked on the data), and an exact permutation p-value over
seeds (``scipy.stats.permutation_test``). Verdicts follow one rule (:func:`decide`).

The normalised score is 0 for a random AI agent with the default human and 1 for the expert's
own AI half with it (the team sanity band, :func:`~sb3_teampref.evaluation.team_sanity_band`),
one band per env for every report (:func:`shipped_sanity_bands`); for a domain without such an
expert (a scripted default human), 1 is the final return of the grid's SAC reference on the true
reward, and without that the domain is left out of the aggregate. Only finished cells enter the
aggregate and the claims; the figures also draw the evaluations of unfinished cells so far.
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sb3_teampref.experiments.cell import CELL_FILES, provenance, read_json
from sb3_teampref.experiments.spec import Cell, ExperimentSpec
from sb3_teampref.zoo.plots import plot_curves

__all__ = [
    "ALPHA",
    "BC_GAP_TARGET",
    "CONFIDENCE",
    "LATE_EVALUATIONS",
    "NEAR_OPTIMAL",
    "POOLED_IQM_MIN_RUNS",
    "PROTOCOLS",
    "READINGS",
    "RESULT_COLUMNS",
    "SANITY_BANDS",
    "Claim",
    "ClaimRow",
    "Effect",
    "bc_gap_closed",
    "cell_readings",
    "claims_markdown",
    "collect_results",
    "compare_runs",
    "decide",
    "evaluate_claims",
    "final_scores",
    "load_results",
    "mean_interval",
    "method_comparison",
    "normalised_readings",
    "paired_interval",
    "permutation_p",
    "plot_aggregate",
    "plot_curves",
    "plot_figure4",
    "plot_figure5",
    "plot_references",
    "reference_agreement",
    "render_report",
    "runs_are_paired",
    "sanity_bands",
    "shipped_sanity_bands",
    "welch_interval",
    "write_report",
]

RESULT_COLUMNS = (
    "env_id",
    "condition",
    "method",
    "seed",
    "timestep",
    "return_mean",
    "return_std",
    "success_rate",
    "labels",
    "training_return_mean",
    "wall_seconds",
)
#: Claim 5's threshold: a normalised score of at least this is "near-optimal".
NEAR_OPTIMAL = 0.9
#: The share of the gap between random actions after the budget and full access that the
#: behaviour-cloned human should close (issue 15's target).
BC_GAP_TARGET = 0.5
#: The verdicts' reading, fixed before the cells run: each finished cell's mean over its last
#: this many evaluations (more episodes than the final evaluation alone, and still late).
LATE_EVALUATIONS = 3
#: Every interval's confidence level.
CONFIDENCE = 0.95
#: A verdict needs its exact one-sided permutation p at or below this (where the seeds allow it).
ALPHA = 0.05
#: rliable's IQM (with a stratified bootstrap) only for groups pooling at least this many runs
#: over two or more envs; a mean of 3 runs is called a mean.
POOLED_IQM_MIN_RUNS = 10
#: The readings of a cell's curve: the verdict's first, then the two beside it.
READINGS = {
    "late": f"mean of the last {LATE_EVALUATIONS} evaluations (the verdict)",
    "final": "final evaluation",
    "curve": "mean over the curve (area under it)",
}
#: The two protocols a claim is judged under: the column each reads, and its name.
PROTOCOLS = {
    "evaluation": ("return_mean", "with the real human"),
    "training": ("training_return_mean", "as the team trained"),
}
#: The one team sanity band per env that every report normalises with (package data).
SANITY_BANDS = Path(__file__).with_name("sanity_bands.json")
#: Figure 4's columns: the condition each one sets against Specified Orchestration; the last,
#: beyond the paper, also draws ``partial_access`` (random actions after the budget), dashed.
FIGURE4_COLUMNS = (
    ("flexible", "(a) Human Flexibility"),
    ("no_access", "(b) no access"),
    ("partial_access", "(c) partial access"),
    ("partial_access_bc", "(d) partial access, cloned human after"),
)
_METHOD_COLORS = {"pebble": "tab:blue", "rune": "tab:red", "surf": "tab:green"}
_PAPER_METHODS = ("pebble", "rune", "surf")
_REFERENCE = "sac"
_BOOTSTRAP_REPS = 5000
#: Env kwargs in which two conditions may differ and still be one run up to the budget step.
_AFTER_BUDGET_KWARGS = {"access_budget", "human_after_budget"}
_P_TOLERANCE = 1e-9


def collect_results(spec: ExperimentSpec, out: str | Path):
    """The tidy table of every evaluation written so far, as a pandas ``DataFrame``.

    Its columns are :data:`RESULT_COLUMNS` plus ``finished`` (the cell has its ``result.json``).
    """
    import pandas as pd

    rows = []
    for cell in spec.cells():
        folder = Path(out) / cell.key
        evaluations = read_json(folder / CELL_FILES["evaluations"]) or []
        finished = (folder / CELL_FILES["result"]).exists()
        for e in evaluations:
            rows.append(
                {
                    "env_id": cell.env_id,
                    "condition": cell.condition,
                    "method": cell.method,
                    "seed": cell.seed,
                    **{k: e.get(k) for k in RESULT_COLUMNS[4:]},
                    "finished": finished,
                }
            )
    return pd.DataFrame(rows, columns=[*RESULT_COLUMNS, "finished"])


def load_results(path: str | Path):
    """A ``results.csv`` written by :func:`write_report`, as the ``DataFrame`` of :func:`collect_results`.

    A file from an earlier version lacks the newer columns (``training_return_mean``): they
    read as empty.
    """
    import pandas as pd

    df = pd.read_csv(path)
    df["finished"] = df["finished"].astype(bool)
    columns = [*RESULT_COLUMNS, "finished"]
    return df.reindex(columns=[*columns, *(c for c in df.columns if c not in columns)])


# ---------------------------------------------------------------------- the sanity band
def shipped_sanity_bands() -> dict[str, dict[str, Any]]:
    """The package's team sanity band per env (:data:`SANITY_BANDS`): the one every report uses.

    Each was computed once (5 episodes per reference agent) and says where (``computed_on``),
    which report first shipped it (``taken_from``), why that one where shipped reports
    disagreed (``why``) and the values they had (``other_values``).
    """
    data = json.loads(SANITY_BANDS.read_text())
    return {env_id: band for env_id, band in data.items() if not env_id.startswith("_")}


def sanity_bands(spec: ExperimentSpec, cache: Path, n_episodes: int = 5) -> dict[str, dict[str, Any]]:
    """The team sanity band of each env of the grid: the package's, else computed once and kept.

    An env with a band in the package (:func:`shipped_sanity_bands`) always gets that band, so
    two reports never normalise one env differently. Another env's band is computed here (a
    rollout: like any, it differs with the CPU), recorded with where (``"computed_on"``:
    :func:`~sb3_teampref.experiments.cell.provenance` and the episodes) and kept in ``cache``,
    which then lists every band the report used (``"source"``: ``"package"`` or
    ``"computed by this report"``).
    """
    from sb3_teampref.evaluation import team_sanity_band

    shipped = shipped_sanity_bands()
    cached = read_json(cache) or {}
    bands: dict[str, dict[str, Any]] = {}
    for env_id in spec.envs:
        if env_id in shipped:
            bands[env_id] = {**shipped[env_id], "source": "package"}
        elif env_id in cached and cached[env_id].get("source") != "package":
            bands[env_id] = cached[env_id]
        else:
            bands[env_id] = team_sanity_band(env_id, n_episodes=n_episodes)
            bands[env_id]["computed_on"] = {**provenance(), "episodes": n_episodes}
            bands[env_id]["source"] = "computed by this report"
    kept = {k: v for k, v in cached.items() if k not in bands and isinstance(v, dict) and v.get("source") != "package"}
    record = {**kept, **bands}
    if record != cached:
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_text(json.dumps(record, indent=1) + "\n")
    return bands


def _score_range(df, env_id: str, band: dict[str, Any]) -> tuple[float, float] | None:
    """(floor, ceiling) of the normalised score on one env, or ``None`` if it has no ceiling."""
    floor = band["random_ai"]["mean"]
    if "expert_ai" in band:
        return floor, band["expert_ai"]["mean"]
    ref = _final(df[(df.env_id == env_id) & (df.method == _REFERENCE)])
    if ref.empty:
        return None
    return floor, float(ref.return_mean.mean())


# ---------------------------------------------------------------------- readings
_CELL_KEYS = ["env_id", "condition", "method", "seed"]


def _last_evaluations(df, n: int):
    """The last ``n`` evaluations of each finished cell, whole rows."""
    done = df[df.finished.astype(bool)]  # (an empty table's column is of objects: a mask still)
    return done.sort_values("timestep", kind="stable").groupby(_CELL_KEYS).tail(n)


def _final(df):
    """The last evaluation of each finished cell: its whole row (a value it lacks stays NaN)."""
    return _last_evaluations(df, 1).sort_values(_CELL_KEYS).reset_index(drop=True)


def cell_readings(df, column: str = "return_mean"):
    """Each finished cell's readings of ``column``, one row a cell (:data:`READINGS`).

    ``late``: the mean over its last :data:`LATE_EVALUATIONS` evaluations (the verdicts');
    ``final``: its last evaluation; ``curve``: the mean over all its evaluations (the area under
    the curve, the evaluations being evenly spaced). A reading over a row that lacks the value
    (a cell from before ``training_return_mean`` was recorded) is NaN.
    """
    import pandas as pd

    rows = []
    done = df[df.finished.astype(bool)].sort_values("timestep", kind="stable")
    for key, group in done.groupby(_CELL_KEYS, sort=True):
        values = group[column].to_numpy(dtype=float)
        rows.append(
            {
                **dict(zip(_CELL_KEYS, key, strict=True)),
                "late": float(np.mean(values[-LATE_EVALUATIONS:])),
                "final": float(values[-1]),
                "curve": float(np.mean(values)),
            }
        )
    return pd.DataFrame(rows, columns=[*_CELL_KEYS, *READINGS])


def normalised_readings(df, bands: dict[str, dict[str, Any]], column: str = "return_mean"):
    """:func:`cell_readings` as normalised scores; an env without a ceiling is left out."""
    readings = cell_readings(df, column)
    keep = []
    for env_id, group in readings.groupby("env_id", sort=False):
        span = _score_range(df, env_id, bands[env_id])
        if span is None:
            continue
        group = group.copy()
        group[list(READINGS)] = (group[list(READINGS)] - span[0]) / (span[1] - span[0])
        keep.append(group)
    if not keep:
        return readings.iloc[0:0]
    import pandas as pd

    return pd.concat(keep, ignore_index=True)


def final_scores(df, bands: dict[str, dict[str, Any]]) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    """Final normalised scores: ``{(method, condition): {env_id: scores over seeds}}``."""
    return _scores_by_group(normalised_readings(df, bands), "final")


def _scores_by_group(readings, reading: str) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    scores: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    for (method, condition, env_id), group in readings.groupby(["method", "condition", "env_id"]):
        scores.setdefault((method, condition), {})[env_id] = group.sort_values("seed")[reading].to_numpy(dtype=float)
    return scores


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


# ---------------------------------------------------------------------- statistics
def welch_interval(a, b, confidence: float = CONFIDENCE, axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """Welch's t-interval of ``mean(a) - mean(b)`` for independent samples, along ``axis``.

    Its coverage holds at small n for normal data (about 95% at 3 against 3, where the
    percentile bootstrap covers about 75-80%: ``tests/test_experiments.py`` simulates both).
    """
    from scipy import stats

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ci = stats.ttest_ind(a, b, equal_var=False, axis=axis).confidence_interval(confidence)
    return np.asarray(ci.low, dtype=float), np.asarray(ci.high, dtype=float)


def paired_interval(a, b, confidence: float = CONFIDENCE, axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """The paired t-interval of ``mean(a - b)``: pair ``i`` of ``a`` and ``b`` share their seed."""
    from scipy import stats

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ci = stats.ttest_rel(a, b, axis=axis).confidence_interval(confidence)
    return np.asarray(ci.low, dtype=float), np.asarray(ci.high, dtype=float)


def mean_interval(x, confidence: float = CONFIDENCE, axis: int = -1) -> tuple[np.ndarray, np.ndarray]:
    """The one-sample t-interval of ``mean(x)``."""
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
        return bool(np.isfinite(self.low) and np.isfinite(self.high))

    def to_dict(self) -> dict[str, Any]:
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
    :param paired: the runs are paired by common random numbers (:func:`runs_are_paired`).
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
    """
    if not effect.has_ci:
        return f"{flat} (one seed: no CI)" if min(effect.n) < 2 else f"{flat} (no CI)", False
    ci_only = effect.min_p > ALPHA + _P_TOLERANCE
    if effect.low > 0 and (ci_only or effect.p_greater <= ALPHA + _P_TOLERANCE):
        return up, ci_only
    if effect.high < 0 and (ci_only or effect.p_less <= ALPHA + _P_TOLERANCE):
        return down, ci_only
    return flat, False


def _differs_only_after_the_budget(spec: ExperimentSpec, env_id: str, method: str, a: str, b: str) -> float | None:
    """The budget step up to which conditions ``a`` and ``b`` run alike, or ``None``.

    Two conditions can be one run up to a step only when their env kwargs differ in nothing but
    the access budget and the human after it, and one budget ends before the last step.
    """
    if a == b or a not in spec.conditions or b not in spec.conditions:
        return None
    kwargs = [spec.env_kwargs(Cell(env_id, c, method, 0)) for c in (a, b)]
    keys = set(kwargs[0]) | set(kwargs[1])
    if any(kwargs[0].get(k) != kwargs[1].get(k) for k in keys - _AFTER_BUDGET_KWARGS):
        return None
    budget = min(float(k.get("access_budget", 1.0)) for k in kwargs)
    if budget >= 1.0:
        return None
    return round(budget * spec.n_timesteps[env_id])


def runs_are_paired(spec: ExperimentSpec, df, env_id: str, method: str, a: str, b: str) -> bool:
    """Whether the finished runs of conditions ``a`` and ``b`` (one env and method) are paired.

    Paired by common random numbers: the same seed of two conditions that differ only after the
    access budget (``specified``, ``partial_access``, ``partial_access_bc``) is one run up to
    the budget step where the code makes it so. Checked on the data, not assumed: both have the
    same seeds, and every seed's evaluations up to the budget step are there and equal to the
    last digit. Cells made before the code paired them (the shipped ``partial_access_bc`` cells)
    fail the check, and are compared as independent runs.
    """
    end = _differs_only_after_the_budget(spec, env_id, method, a, b)
    if end is None:
        return False
    done = df[df.finished & (df.env_id == env_id) & (df.method == method)]
    runs = {c: done[done.condition == c] for c in (a, b)}
    seeds = set(runs[a].seed)
    if seeds != set(runs[b].seed) or len(seeds) < 2:
        return False
    for seed in seeds:
        before = [r[(r.seed == seed) & (r.timestep <= end)].sort_values("timestep") for r in runs.values()]
        if before[0].empty or before[0].timestep.tolist() != before[1].timestep.tolist():
            return False
        if before[0].return_mean.tolist() != before[1].return_mean.tolist():
            return False
    return True


def _design(effect: Effect) -> str:
    return {"Welch": "Welch t", "paired": "paired t", "one-sample": "one-sample t"}[effect.design]


def _p_text(effect: Effect) -> str:
    """The exact one-sided p of the claimed direction ("above"; "below" too where the CI lies
    below 0), and the smallest p these seeds allow where that is above ALPHA."""
    if not np.isfinite(effect.p_greater):
        return ""
    text = f"{effect.p_greater:.3f}"
    if effect.has_ci and effect.high < 0:
        text += f"; below: {effect.p_less:.3f}"
    if effect.min_p > ALPHA + _P_TOLERANCE:
        text += f" (min {effect.min_p:.3f})"
    return text


# ---------------------------------------------------------------------- the cloned human's gap
#: The gap's conditions: the cloned human after the budget, random actions after it, full access.
_GAP_CONDITIONS = ("partial_access_bc", "partial_access", "specified")
_GAP_NAMES = {"partial_access_bc": "bc", "partial_access": "random", "specified": "full"}


def _share_interval(
    values: Mapping[str, np.ndarray], paired: Mapping[frozenset, bool], confidence: float = CONFIDENCE
) -> tuple[float, float, float]:
    """``(bc - random) / (full - random)`` of the means and its Fieller interval.

    The interval is every share ``s`` that the contrast ``mean(bc) - mean(random) - s (mean(full)
    - mean(random))`` does not reject at ``confidence`` in a t-test: its variance sums the
    conditions' variances of the mean, with the covariance of the runs that are paired (one
    block a set of paired conditions, which share their seeds), and its degrees of freedom are
    Welch-Satterthwaite's at the point estimate. It is bounded only where the denominator, full -
    random, stands apart from 0; otherwise it is unbounded (``-inf, inf``). NaN bounds with fewer
    than 2 runs a condition.
    """
    from scipy import stats

    bc, rnd, full = (np.asarray(values[c], dtype=float) for c in _GAP_CONDITIONS)
    numerator, denominator = bc.mean() - rnd.mean(), full.mean() - rnd.mean()
    share = float(numerator / denominator) if denominator != 0 else float("nan")
    if min(len(bc), len(rnd), len(full)) < 2:
        return share, float("nan"), float("nan")
    blocks: list[list[int]] = []
    for i, condition in enumerate(_GAP_CONDITIONS):
        for block in blocks:
            if any(paired.get(frozenset((condition, _GAP_CONDITIONS[j])), False) for j in block):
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


def _gap_reading(values: Mapping[str, np.ndarray], paired: Mapping[frozenset, bool]) -> dict[str, Any]:
    """One reading of the gap: each condition's returns, the two differences, the share."""
    share, low, high = _share_interval(values, paired)
    differences = {}
    for name, (a, b) in {
        "bc_minus_random": ("partial_access_bc", "partial_access"),
        "full_minus_random": ("specified", "partial_access"),
    }.items():
        effect = compare_runs(values[a], values[b], paired=paired.get(frozenset((a, b)), False))
        differences[name] = effect
    if np.isnan(low):
        verdict = "inconclusive (one seed: no CI)"
    elif decide(differences["full_minus_random"])[0] != "holds":
        verdict = "inconclusive (no gap: full access is within seed noise of random actions)"
    else:
        verdict = "met" if low >= BC_GAP_TARGET else "not met" if high < BC_GAP_TARGET else "inconclusive"
    return {
        "returns": {c: {"mean": float(np.mean(v)), "std": float(np.std(v)), "n": len(v)} for c, v in values.items()},
        "gap_closed": share,
        "gap_closed_ci95": [low, high],
        "differences": differences,
        "verdict": verdict,
    }


def bc_gap_closed(spec: ExperimentSpec, df) -> list[dict[str, Any]]:
    """The share of the gap that a behaviour-cloned human closes after the access budget.

    Per env and method with finished ``partial_access_bc``, ``partial_access`` and ``specified``
    cells: ``(bc - random) / (full - random)`` of the mean returns, where *random* is
    ``partial_access`` (random human actions after the budget, the paper) and *full* is
    ``specified``; 0 means BC is no better than random actions, 1 that it matches full access.
    Its 95% CI is Fieller's (:func:`_share_interval`): Welch-like for independent runs, with the
    covariance of runs paired by common random numbers (:func:`runs_are_paired`).

    The verdict reads each cell's mean over its last :data:`LATE_EVALUATIONS` evaluations with
    the real human (``verdict``; ``training_verdict``: the same on the training episodes, with the
    human who acted): *met* when the CI lies at or above :data:`BC_GAP_TARGET`, *not met* when
    below, *inconclusive* when it straddles it. A share is a ratio, and means nothing where its
    denominator does not stand apart from 0: where full - random does not hold above 0 by
    :func:`decide`, the verdict is *inconclusive (no gap)*, whatever the share's CI says.

    ``readings[protocol][reading]`` has every protocol and reading (:data:`READINGS`); the flat
    keys are the older layout: ``gap_closed`` (final evaluation), ``late_gap_closed`` (the
    verdict's), ``training_gap_closed`` (the final training window, ``None`` where a cell did not
    record it), each with ``_ci95``, and ``return_differences`` (``[point, low, high]``).
    """
    rows: list[dict[str, Any]] = []
    if not set(_GAP_CONDITIONS) <= set(spec.conditions) or df.empty or not df.finished.astype(bool).any():
        return rows
    readings = {protocol: cell_readings(df, column) for protocol, (column, _) in PROTOCOLS.items()}
    for env_id in spec.envs:
        for method in spec.methods:
            frames = {
                protocol: {c: r[(r.env_id == env_id) & (r.method == method) & (r.condition == c)] for c in _GAP_CONDITIONS}
                for protocol, r in readings.items()
            }
            if any(g.empty for g in frames["evaluation"].values()):
                continue
            paired = {
                frozenset((a, b)): runs_are_paired(spec, df, env_id, method, a, b)
                for i, a in enumerate(_GAP_CONDITIONS)
                for b in _GAP_CONDITIONS[i + 1 :]
            }
            entries: dict[str, dict[str, Any] | None] = {}
            for protocol, groups in frames.items():
                values = {r: {c: g.sort_values("seed")[r].to_numpy(dtype=float) for c, g in groups.items()} for r in READINGS}
                entries[protocol] = {
                    r: None if any(np.isnan(x).any() for x in v.values()) else _gap_reading(v, paired) for r, v in values.items()
                }
            evaluation, training = entries["evaluation"], entries["training"]
            late_training = training["late"]

            def legacy(entry):
                if entry is None:
                    return None
                return {k: [e.effect, e.low, e.high] for k, e in entry["differences"].items()}

            rows.append(
                {
                    "env_id": env_id,
                    "method": method,
                    "seeds": {c: g.seed.sort_values().tolist() for c, g in frames["evaluation"].items()},
                    "paired": {"-".join(sorted(k)): v for k, v in paired.items()},
                    "verdict_reading": READINGS["late"],
                    "verdict": evaluation["late"]["verdict"],
                    "training_verdict": "not recorded" if late_training is None else late_training["verdict"],
                    "target": BC_GAP_TARGET,
                    "readings": {
                        protocol: {
                            r: None if e is None else {**e, "differences": {k: d.to_dict() for k, d in e["differences"].items()}}
                            for r, e in entry.items()
                        }
                        for protocol, entry in entries.items()
                    },
                    "final_return": evaluation["final"]["returns"],
                    "gap_closed": evaluation["final"]["gap_closed"],
                    "gap_closed_ci95": evaluation["final"]["gap_closed_ci95"],
                    "training_final_return": None if training["final"] is None else training["final"]["returns"],
                    "training_gap_closed": None if training["final"] is None else training["final"]["gap_closed"],
                    "training_gap_closed_ci95": None if training["final"] is None else training["final"]["gap_closed_ci95"],
                    "late_evaluations": LATE_EVALUATIONS,
                    "late_final_return": evaluation["late"]["returns"],
                    "late_gap_closed": evaluation["late"]["gap_closed"],
                    "late_gap_closed_ci95": evaluation["late"]["gap_closed_ci95"],
                    "return_differences": {
                        "evaluation": legacy(evaluation["final"]),
                        "as_it_trains": legacy(training["final"]),
                        "last_evaluations": legacy(evaluation["late"]),
                    },
                }
            )
    return rows


# ---------------------------------------------------------------------- methods and references
def _reading_effects(a, b) -> dict[str, Effect]:
    """``a - b`` of two groups' readings (one row a seed; independent runs) per reading."""
    return {r: compare_runs(a[r].to_numpy(dtype=float), b[r].to_numpy(dtype=float)) for r in READINGS}


def _difference_entry(effects: dict[str, Effect], name: str) -> dict[str, Any]:
    """The verdict's difference (the late reading) and every reading beside it."""
    late = effects["late"]
    verdict, ci_only = decide(late, f"{name} higher", f"{name} lower", "agree within seed noise")
    return {
        "difference": late.effect,
        "difference_ci95": [late.low, late.high],
        "p_greater": late.p_greater,
        "p_less": late.p_less,
        "min_p": late.min_p,
        "verdict": verdict,
        "ci_only": ci_only,
        "readings": {
            r: {**e.to_dict(), "verdict": decide(e, f"{name} higher", f"{name} lower", "agree within seed noise")[0]}
            for r, e in effects.items()
        },
    }


def method_comparison(spec: ExperimentSpec, df) -> list[dict[str, Any]]:
    """The methods under Specified Orchestration, side by side (issue 20's table).

    Per env and method with finished ``specified`` cells: the final return per seed, its mean and
    std, the mean of each cell's last :data:`LATE_EVALUATIONS` evaluations and the mean over
    every evaluation of the curve (averaged over seeds: how early it learns), the wall seconds of
    a cell (training and evaluations, from its last evaluation), and ``method - first`` against
    the grid's first method: on the verdict's reading (the last evaluations) with its Welch
    95% CI, exact permutation p and verdict (:func:`decide`: "higher", "lower" or "agree within
    seed noise"), and every reading beside it (``readings``). Runs of two methods are
    independent. Empty for a grid with one method.
    """
    rows: list[dict[str, Any]] = []
    final = _final(df)
    if len(spec.methods) < 2 or "specified" not in spec.conditions or final.empty:
        return rows
    readings = cell_readings(df)
    for env_id in spec.envs:
        sub = final[(final.env_id == env_id) & (final.condition == "specified")]
        here = readings[(readings.env_id == env_id) & (readings.condition == "specified")]
        groups = {m: here[here.method == m].sort_values("seed") for m in spec.methods}
        first = groups[spec.methods[0]]
        for method in spec.methods:
            runs = sub[sub.method == method].sort_values("seed")
            if runs.empty:
                continue
            values = runs.return_mean.to_numpy(dtype=float)
            entry = None
            if method != spec.methods[0] and not first.empty:
                entry = _difference_entry(_reading_effects(groups[method], first), method)
            rows.append(
                {
                    "env_id": env_id,
                    "method": method,
                    "final_return": dict(zip(runs.seed.tolist(), values.tolist(), strict=True)),
                    "mean": float(values.mean()),
                    "std": float(values.std()),
                    "late_mean": float(groups[method].late.mean()),
                    "curve_mean": float(groups[method].curve.mean()),
                    "wall_seconds": float(runs.wall_seconds.mean()),
                    "versus": spec.methods[0],
                    **(
                        entry
                        or {"difference": None, "difference_ci95": None, "verdict": None, "ci_only": False, "readings": None}
                    ),
                }
            )
    return rows


def reference_agreement(spec: ExperimentSpec, df) -> list[dict[str, Any]]:
    """FastSAC against SB3's SAC, both on the true team reward: do they learn alike?

    Per env with finished ``fastsac`` and ``sac`` reference cells: the final returns per seed,
    and ``fastsac - sac`` of the means of each cell's last :data:`LATE_EVALUATIONS` evaluations
    (the verdict's reading; ``readings`` has the final evaluation and the curve too) with its
    Welch 95% CI and exact permutation p. *Agree within seed noise* unless :func:`decide` finds
    one higher.
    """
    final = _final(df)
    rows: list[dict[str, Any]] = []
    if not {"sac", "fastsac"} <= set(spec.references) or final.empty:
        return rows
    readings = cell_readings(df)
    for env_id in spec.envs:
        sub = final[(final.env_id == env_id) & (final.condition == "specified")]
        runs = {m: sub[sub.method == m].sort_values("seed") for m in ("fastsac", "sac")}
        if any(r.empty for r in runs.values()):
            continue
        here = readings[(readings.env_id == env_id) & (readings.condition == "specified")]
        groups = {m: here[here.method == m].sort_values("seed") for m in ("fastsac", "sac")}
        returns = {m: r.return_mean.to_numpy(dtype=float) for m, r in runs.items()}
        rows.append(
            {
                "env_id": env_id,
                "final_return": {m: dict(zip(r.seed.tolist(), returns[m].tolist(), strict=True)) for m, r in runs.items()},
                "mean": {m: float(v.mean()) for m, v in returns.items()},
                "std": {m: float(v.std()) for m, v in returns.items()},
                "late_mean": {m: float(g.late.mean()) for m, g in groups.items()},
                **_difference_entry(_reading_effects(groups["fastsac"], groups["sac"]), "fastsac"),
            }
        )
    return rows


# ---------------------------------------------------------------------- claims
#: The readings that decide a claim's verdict: the late reading, and claim 3's drop.
_VERDICT_READINGS = ("late", "drop")


@dataclass
class ClaimRow:
    """One comparison of a claim, under one protocol and one reading.

    ``effect`` is ``None`` where the cells did not record what the protocol reads ("not
    recorded"), or for an information row (``text``: a pooled IQM). ``ci_only``: the verdict
    rests on the CI alone (the seeds allow no exact p at or below :data:`ALPHA`).
    """

    comparison: str
    protocol: str
    reading: str
    effect: Effect | None
    verdict: str
    ci_only: bool = False
    text: str = ""

    @property
    def decides(self) -> bool:
        return self.reading in _VERDICT_READINGS

    def measured(self) -> str:
        """The effect and its CI, as ``claims.md`` writes it."""
        if self.text:
            return self.text
        e = self.effect
        if e is None:
            return "not recorded"
        name = "drop " if self.reading == "drop" else ""
        if e.design == "one-sample":
            point, low, high = e.effect + e.offset, e.low + e.offset, e.high + e.offset
            ci = "(one seed: no CI)" if not e.has_ci else f"[{low:.2f}, {high:.2f}]"
            versus = f" vs {e.offset:g}" if e.offset else ""
            return f"{name}{point:.2f} {ci}{versus}"
        ci = "(one seed: no CI)" if not e.has_ci else f"[{e.low:+.2f}, {e.high:+.2f}]"
        return f"{e.effect:+.2f} {ci}"

    def groups(self) -> str:
        e = self.effect
        if e is None:
            return ""
        return " vs ".join(f"{m:.2f} (n={n})" for m, n in zip(e.means, e.n, strict=True))


@dataclass
class Claim:
    """One claim of the paper, as measured.

    ``verdict``: with the real human (the evaluations, this package's protocol);
    ``training_verdict``: as the team trained (the training episodes, the paper's curves); each
    on the verdict's reading (:data:`READINGS`). ``scope`` names the methods measured where the
    claim is about all three and fewer ran ("PEBBLE only"). ``ci_only``: per protocol, whether
    the verdict rests on a CI alone (:func:`decide`).
    """

    number: int
    text: str
    verdict: str
    rows: list[ClaimRow]
    note: str = ""
    training_verdict: str = "not measured"
    scope: str = ""
    ci_only: dict[str, bool] = field(default_factory=dict)

    def verdicts(self) -> dict[str, str]:
        return {"evaluation": self.verdict, "training": self.training_verdict}


def _combine(verdicts: Sequence[str]) -> str:
    if not verdicts:
        return "not measured"
    if all(v == "holds" for v in verdicts):
        return "holds"
    if any(v == "does not hold" for v in verdicts):
        return "does not hold"
    return "inconclusive"


def _protocol_verdict(rows: Sequence[ClaimRow], protocol: str) -> tuple[str, bool]:
    """A claim's verdict under one protocol: every deciding comparison's, combined."""
    deciding = [r for r in rows if r.protocol == protocol and r.decides]
    if not deciding:
        return ("not measured" if protocol == "evaluation" else "not recorded"), False
    recorded = [r for r in deciding if r.effect is not None]
    if not recorded:
        return "not recorded", False
    verdict = _combine([r.verdict for r in recorded])
    ci_only = verdict in ("holds", "does not hold") and any(r.ci_only for r in recorded if r.verdict == verdict)
    if len(recorded) < len(deciding):
        verdict += " (where recorded)"
    return verdict, ci_only


def _group(frame, env_id: str, condition: str, method: str):
    return frame[(frame.env_id == env_id) & (frame.condition == condition) & (frame.method == method)].sort_values("seed")


def _effect_of(ga, gb, reading: str, paired: bool) -> Effect | None:
    """``a - b`` of one reading, or ``None`` where a run lacks it."""
    if paired:
        both = ga.merge(gb, on="seed", suffixes=("_a", "_b"))
        a, b = both[f"{reading}_a"], both[f"{reading}_b"]
    else:
        a, b = ga[reading], gb[reading]
    if a.empty or b.empty or a.isna().any() or b.isna().any():
        return None
    return compare_runs(a.to_numpy(dtype=float), b.to_numpy(dtype=float), paired=paired)


def _comparison_rows(
    spec: ExperimentSpec,
    df,
    scores: dict[str, Any],
    env_id: str,
    a: tuple[str, str],
    b: tuple[str, str],
    comparison: str,
) -> list[ClaimRow]:
    """``a - b`` (each ``(condition, method)``) claimed above 0, under both protocols, every reading."""
    paired = a[1] == b[1] and runs_are_paired(spec, df, env_id, a[1], a[0], b[0])
    rows: list[ClaimRow] = []
    for protocol, frame in scores.items():
        ga, gb = _group(frame, env_id, *a), _group(frame, env_id, *b)
        if ga.empty or gb.empty:
            continue
        effects = {r: _effect_of(ga, gb, r, paired) for r in READINGS}
        if effects["late"] is None:
            rows.append(ClaimRow(comparison, protocol, "late", None, "not recorded"))
            continue
        for reading, effect in effects.items():
            if effect is not None:
                verdict, ci_only = decide(effect)
                rows.append(ClaimRow(comparison, protocol, reading, effect, verdict, ci_only))
    return rows


def _one_sample_rows(scores: dict[str, Any], env_id: str, group: tuple[str, str], threshold: float, comparison: str):
    """``mean(group) >= threshold`` under both protocols, every reading."""
    rows: list[ClaimRow] = []
    for protocol, frame in scores.items():
        g = _group(frame, env_id, *group)
        if g.empty:
            continue
        if g.late.isna().any():
            rows.append(ClaimRow(comparison, protocol, "late", None, "not recorded"))
            continue
        for reading in READINGS:
            if g[reading].isna().any():
                continue
            effect = compare_runs(g[reading].to_numpy(dtype=float), offset=threshold)
            verdict, ci_only = decide(effect)
            rows.append(ClaimRow(comparison, protocol, reading, effect, verdict, ci_only))
    return rows


def _pooled_row(scores: dict[str, Any], groups: dict[str, tuple[str, str]], envs: Sequence[str], comparison: str):
    """rliable's IQM of each group pooled over ``envs`` (evaluation, late reading), where each
    pools at least :data:`POOLED_IQM_MIN_RUNS` runs over two or more envs; else ``None``."""
    if len(envs) < 2:
        return None
    per_group = _scores_by_group(scores["evaluation"], "late")
    matrices = {name: _matrix(per_group.get((m, c), {}), envs) for name, (c, m) in groups.items()}
    if not all(_pools_enough(x) and x.shape[1] == len(envs) for x in matrices.values()):
        return None
    est = _iqm_ci(matrices)
    text = " vs ".join(
        f"{name} IQM {p:.2f} [{lo:.2f}, {hi:.2f}] ({matrices[name].size} runs)" for name, (p, lo, hi) in est.items()
    )
    return ClaimRow(comparison, "evaluation", "pooled", None, "(not the verdict)", text=text)


def _drop_rows(cell_df, end: int, span: tuple[float, float], comparison: str) -> list[ClaimRow]:
    """Per seed, the reading at the last evaluation at or before step ``end`` minus the next one,
    normalised by ``span``: one-sample, under both protocols."""
    rows = []
    for protocol, (column, _) in PROTOCOLS.items():
        drops = []
        for _, seed_df in cell_df.groupby("seed"):
            before = seed_df[seed_df.timestep <= end].sort_values("timestep")
            after = seed_df[seed_df.timestep > end].sort_values("timestep")
            if before.empty or after.empty:
                continue
            first_after, last_before = (
                float(np.nan if x is None else x) for x in (after[column].iloc[0], before[column].iloc[-1])
            )
            drops.append((last_before - first_after) / (span[1] - span[0]))
        if not drops:
            continue
        if np.isnan(drops).any():
            rows.append(ClaimRow(comparison, protocol, "drop", None, "not recorded"))
            continue
        effect = compare_runs(np.array(drops, dtype=float))
        verdict, ci_only = decide(effect)
        rows.append(ClaimRow(comparison, protocol, "drop", effect, verdict, ci_only))
    return rows


def _scope(rows: Sequence[ClaimRow]) -> str:
    """ "PEBBLE only" where a claim about all three methods measured fewer."""
    measured = sorted({r.comparison.split(":", 1)[0].split(" ", 1)[0] for r in rows if r.effect is not None})
    measured = [m for m in _PAPER_METHODS if m in measured]
    if not measured or len(measured) == len(_PAPER_METHODS):
        return ""
    return " and ".join(m.upper() for m in measured) + " only"


def _claim(number: int, text: str, rows: list[ClaimRow], note: str = "", scoped: bool = True) -> Claim:
    (verdict, ci_eval), (training, ci_train) = (_protocol_verdict(rows, p) for p in PROTOCOLS)
    if verdict == "not measured":
        training = "not measured"
    scope = _scope(rows) if scoped and verdict != "not measured" else ""
    disagree = [v.split(" (")[0] for v in (verdict, training)]
    if set(disagree) <= {"holds", "does not hold", "inconclusive"} and disagree[0] != disagree[1]:
        deciding = [r for r in rows if r.decides and r.effect is not None]
        detail = "; ".join(f"{PROTOCOLS[r.protocol][1]}, {r.comparison}: {r.measured()}: {r.verdict}" for r in deciding)
        note = (
            f"The two protocols disagree ({PROTOCOLS['evaluation'][1]}: {disagree[0]}; "
            f"{PROTOCOLS['training'][1]}: {disagree[1]}): {detail}. The team as it trained meets random human "
            "actions once a partial budget is spent, and acts with SAC's sampled actions; the evaluation meets the "
            "real human with full access, acting deterministically (docs/guide/deviations.md)." + (f" {note}" if note else "")
        )
    return Claim(number, text, verdict, rows, note, training, scope, {"evaluation": ci_eval, "training": ci_train})


def evaluate_claims(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]]) -> list[Claim]:
    """The paper's five claims (sections 6.3, 6.4) against the finished cells of the grid.

    Each comparison is made per method and env on normalised scores, under both protocols
    (:data:`PROTOCOLS`) and every reading (:data:`READINGS`); the verdicts read each cell's mean
    over its last :data:`LATE_EVALUATIONS` evaluations (claim 3's drop: the last evaluation at or
    before the budget step minus the next one), by :func:`decide`, combined over comparisons
    (*holds* when every one holds, *does not hold* when one does not).
    """
    scores = {protocol: normalised_readings(df, bands, column) for protocol, (column, _) in PROTOCOLS.items()}
    methods = spec.methods
    claims = []

    def pairwise(cond_a: str, cond_b: str) -> list[ClaimRow]:
        rows: list[ClaimRow] = []
        for method in methods:
            for env_id in spec.envs:
                label = f"{method} on {env_id}: {cond_a} - {cond_b}"
                rows += _comparison_rows(spec, df, scores, env_id, (cond_a, method), (cond_b, method), label)
            pooled = _pooled_row(
                scores, {cond_a: (cond_a, method), cond_b: (cond_b, method)}, spec.envs, f"{method}, pooled over envs"
            )
            rows += [pooled] if pooled else []
        return rows

    claims.append(
        _claim(1, "Specified Orchestration beats Human Flexibility with 3 policies.", pairwise("specified", "flexible"))
    )
    claims.append(
        _claim(2, "No access falls below Specified Orchestration, for every method.", pairwise("specified", "no_access"))
    )

    # 3: the drop when access ends (within each cell), then partial between no access and full access.
    rows: list[ClaimRow] = []
    if "partial_access" in spec.conditions:
        for method in methods:
            for env_id in spec.envs:
                cell_df = df[(df.env_id == env_id) & (df.method == method) & (df.condition == "partial_access") & df.finished]
                span = _score_range(df, env_id, bands[env_id])
                if cell_df.empty or span is None:
                    continue
                budget = spec.env_kwargs(Cell(env_id, "partial_access", method, 0)).get("access_budget", 1.0)
                end = round(budget * spec.n_timesteps[env_id])
                label = f"{method} on {env_id}: last evaluation with access (step <= {end}) - the next"
                rows += _drop_rows(cell_df, end, span, label)
                if {"no_access", "specified"} <= set(spec.conditions):
                    for a, b in (("partial_access", "no_access"), ("specified", "partial_access")):
                        rows += _comparison_rows(
                            spec, df, scores, env_id, (a, method), (b, method), f"{method} on {env_id}: {a} - {b}"
                        )
    claims.append(_claim(3, "Partial access drops once access ends, and ends between no access and full access.", rows))

    fig5_envs = ["MAWalker-v0", "MAHopper-v0", "MAAnt-v0", "MASwimmer-v0"]
    rows = []
    if "specified" in spec.conditions and "rune" in methods:
        envs = [e for e in fig5_envs if e in spec.envs]
        for other in ("surf", "pebble"):
            if other not in methods:
                continue
            for env_id in envs:
                rows += _comparison_rows(
                    spec, df, scores, env_id, ("specified", "rune"), ("specified", other), f"rune - {other} on {env_id}"
                )
            pooled = _pooled_row(
                scores, {"rune": ("specified", "rune"), other: ("specified", other)}, envs, f"rune vs {other}, pooled"
            )
            rows += [pooled] if pooled else []
    claims.append(
        _claim(
            4,
            "Under Specified Orchestration, RUNE >= SURF and PEBBLE on Walker, Hopper, Ant and Swimmer.",
            rows,
            note="holds: RUNE above the other by the rule; inconclusive: equal within seed noise, as >= allows.",
            scoped=False,
        )
    )

    rows = []
    if "specified" in spec.conditions:
        for method in methods:
            for env_id in spec.envs:
                label = f"{method} on {env_id}: normalised score >= {NEAR_OPTIMAL}"
                rows += _one_sample_rows(scores, env_id, ("specified", method), NEAR_OPTIMAL, label)
    claims.append(_claim(5, "Under Specified Orchestration, all three methods reach near-optimal returns.", rows))
    return claims


# ---------------------------------------------------------------------- claims.md
_PROTOCOL_LABELS = {"evaluation": "real human", "training": "as trained"}
_READING_LABELS = {
    "late": f"last {LATE_EVALUATIONS} (verdict)",
    "final": "final",
    "curve": "curve mean",
    "drop": "at the budget step (verdict)",
    "pooled": "pooled IQM (not the verdict)",
}


def _scale(spec: ExperimentSpec, df) -> str:
    done = df[df.finished].groupby(["env_id", "condition", "method", "seed"]).ngroups if not df.empty else 0
    steps = ", ".join(f"{e} {n:,}" for e, n in spec.n_timesteps.items())
    return (
        f"Grid `{spec.name}`: {done} of {len(spec.cells())} cells finished; envs and steps: {steps}; "
        f"methods {spec.methods}; conditions {list(spec.conditions)}; seeds {spec.seeds}; profile `{Path(spec.profile).name}`"
        + (f"; params {spec.params}" if spec.params else "")
        + f"; {spec.eval_episodes} evaluation episodes with the real human and full access."
    )


def _rules() -> list[str]:
    """How ``claims.md`` reads: the reading, the statistics, the verdict rule, the protocols."""
    return [
        "**Reading, fixed before the cells ran.** Every verdict reads each finished cell's mean over its last "
        f"{LATE_EVALUATIONS} evaluations. Beside it, deciding nothing: the final evaluation, and the area under "
        "the curve (the mean over all of a cell's evaluations, which are evenly spaced). Claim 3's drop reads the "
        "last evaluation at or before the budget step minus the next one.",
        "",
        "**Statistics.** Scores are normalised per env: 0 = random AI agent with the default human, 1 = the "
        "expert's own AI half (or the SAC reference where there is no expert). An effect is a difference of means "
        f"over seeds. Its {CONFIDENCE:.0%} CI is a Welch t-interval for independent runs, and a paired t-interval "
        "for runs paired by common random numbers: the same seed of two conditions that differ only after the "
        "access budget (specified, partial_access, partial_access_bc), whose evaluations up to the budget step are "
        "equal to the last digit, so that they are one run until then (checked on the data, not assumed). Claim 5 "
        "and claim 3's drop are one-sample t-intervals. p is the exact one-sided permutation p-value over seeds in "
        "the claimed direction (every relabelling of the runs between the two groups, or every sign flip within a "
        "pair; scipy.stats.permutation_test). The t-interval covers close to 95% at these seed counts for normal "
        "data; the percentile bootstrap used before covered about 75-80% at 3 against 3 (a test simulates both). "
        "A mean of 3 runs is called a mean: rliable's IQM, with a stratified bootstrap, appears only where a group "
        f"pools at least {POOLED_IQM_MIN_RUNS} runs over two or more envs, and decides nothing.",
        "",
        f"**Verdict.** *holds* when the CI lies above 0 in the claimed direction and p <= {ALPHA}; *does not hold* "
        f"when the CI lies below 0 and the p of that direction is <= {ALPHA}; *inconclusive* otherwise. The "
        "smallest exact p that n seeds allow is 1/C(n1+n2, n1) for independent groups (3 against 3: 0.050; 2 "
        "against 3: 0.100) and 1/2^n paired or one-sample (3 seeds: 0.125). Where it is above "
        f"{ALPHA}, no exact test can decide, the CI alone does, and the verdict is marked † (it rests on the "
        "t-interval's normal model); the p column gives that smallest p as (min ...).",
        "",
        "**Two protocols, two verdicts.** *With the real human* (this package's): the evaluations, in which the "
        "AI agent acts deterministically with the oracle human and full access, in every condition. *As the team "
        "trained* (the paper's curves, its episodic returns): the training episodes' true return since the "
        "previous evaluation (`training_return_mean`), with the human who acted (random actions once a partial "
        "budget is spent) and SAC's sampled actions; cells from before that record say *not recorded*.",
    ]


def _band_text(env_id: str, band: dict[str, Any]) -> str:
    parts = [f"{k} {band[k]['mean']:.0f} ± {band[k]['std']:.0f}" for k in ("random_ai", "expert_ai") if k in band]
    where = band.get("computed_on") or {}
    if band.get("source") == "package":
        origin = f"the package's band (`sb3_teampref/experiments/{SANITY_BANDS.name}`, every report's)"
        if band.get("taken_from"):
            origin += f", first shipped in `{band['taken_from']}`"
        if where.get("committed_in"):
            origin += f" at {str(where['committed_in'])[:7]}"
        parts.append(origin)
    if where.get("cpu"):
        parts.append(f"computed on {where['cpu']} ({where['cpu_capability']}) at {str(where['git_commit'])[:7]}")
    elif where:
        parts.append("CPU not recorded")
    return f"Sanity band, {env_id}: {'; '.join(parts)}."


def _measured(verdict: str, scope: str) -> str:
    """The scope of a verdict that measured something (none for "not recorded", "not measured")."""
    return "" if verdict.startswith("not ") else scope


def _verdict_text(verdict: str, ci_only: bool, scope: str = "") -> str:
    return f"**{verdict}**" + ("†" if ci_only else "") + (f" ({scope})" if scope else "")


def _row_verdict(row: ClaimRow) -> str:
    if row.effect is None:
        return row.verdict if row.text == "" else "(not the verdict)"
    if row.decides:
        return _verdict_text(row.verdict, row.ci_only)
    return f"*alone: {row.verdict}*"


def _ci(low: float, high: float, fmt: str = "{:.0f}") -> str:
    if np.isnan(low) or np.isnan(high):
        return ""
    if np.isinf(low) or np.isinf(high):
        return " [unbounded]"
    return f" [{fmt.format(low)}, {fmt.format(high)}]"


def _direction_p(entry: dict[str, Any]) -> str:
    """The exact one-sided p in the direction of a difference (its smallest possible beside it)."""
    p = entry["p_greater"] if entry["difference"] >= 0 else entry["p_less"]
    if not np.isfinite(p):
        return ""
    return f"{p:.3f}" + (f" (min {entry['min_p']:.3f})" if entry["min_p"] > ALPHA + _P_TOLERANCE else "")


def _readings_beside(entry: dict[str, Any]) -> str:
    """``final ... ; curve ...`` of a difference entry (:func:`_difference_entry`)."""
    return " | ".join(f"{entry['readings'][r]['effect']:.0f}" + _ci(*entry["readings"][r]["ci95"]) for r in ("final", "curve"))


def claims_markdown(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]]) -> str:
    """``claims.md``: the rules, a summary table of both verdicts, the returns, then each claim."""
    claims = evaluate_claims(spec, df, bands)
    lines = [f"# Claims of the paper, measured: `{spec.name}`", "", _scale(spec, df), ""]
    lines += _rules()
    lines += [
        "",
        f"| # | claim | {PROTOCOLS['evaluation'][1]} (evaluation) | {PROTOCOLS['training'][1]} (the paper's curves) |",
        "|---|---|---|---|",
    ]
    for c in claims:
        cells = [_verdict_text(v, c.ci_only.get(p, False), _measured(v, c.scope)) for p, v in c.verdicts().items()]
        lines.append(f"| {c.number} | {c.text} | {cells[0]} | {cells[1]} |")
    lines += [
        "",
        "## Returns",
        "",
        f"Per group, over seeds (mean ± std): the final evaluation, the mean of each cell's last {LATE_EVALUATIONS} "
        "evaluations (the verdicts' reading), the mean over the curve, and the same last evaluations' training "
        "episodes (as the team trained; empty where the cells did not record them).",
        "",
        f"| env | condition | method | seeds | final return (mean ± std) | last {LATE_EVALUATIONS} evaluations | "
        f"mean over the curve | as trained, last {LATE_EVALUATIONS} | labels |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    final = _final(df)
    readings, training = cell_readings(df), cell_readings(df, "training_return_mean")

    def spread(frame, column: str) -> str:
        values = frame[column].dropna()
        return "" if values.empty or len(values) < len(frame) else f"{values.mean():.0f} ± {values.std(ddof=0):.0f}"

    for (env_id, condition, method), g in final.groupby(["env_id", "condition", "method"], sort=False):
        labels = "" if g.labels.isna().all() else f"{g.labels.mean():.0f}"
        returns = f"{g.return_mean.mean():.0f} ± {g.return_mean.std(ddof=0):.0f}"
        r, t = (_group(x, env_id, condition, method) for x in (readings, training))
        lines.append(
            f"| {env_id} | {condition} | {method} | {len(g)} | {returns} | {spread(r, 'late')} | {spread(r, 'curve')} | "
            f"{spread(t, 'late')} | {labels} |"
        )
    for env_id in spec.envs:
        lines.append("\n" + _band_text(env_id, bands.get(env_id, {})))
    for c in claims:
        title = "; ".join(
            f"{PROTOCOLS[p][1]}: {v}"
            + ("†" if c.ci_only.get(p) else "")
            + (f" ({_measured(v, c.scope)})" if _measured(v, c.scope) else "")
            for p, v in c.verdicts().items()
        )
        lines += ["", f"## Claim {c.number}: {title}", "", c.text, ""]
        if c.rows:
            lines += [
                "| comparison | protocol | reading | groups: mean (n) | effect [95% CI] | CI | exact p (one-sided) | verdict |",
                "|---|---|---|---|---|---|---|---|",
            ]
            for row in c.rows:
                e = row.effect
                lines.append(
                    f"| {row.comparison} | {_PROTOCOL_LABELS[row.protocol]} | {_READING_LABELS[row.reading]} | "
                    f"{row.groups()} | {row.measured()} | {'' if e is None else _design(e)} | "
                    f"{'' if e is None else _p_text(e)} | {_row_verdict(row)} |"
                )
        else:
            lines.append("Not measured by this grid (the cells it needs are not in it, or not finished).")
        if c.note:
            lines += ["", c.note]
    agreement = reference_agreement(spec, df)
    if agreement:
        lines += [
            "",
            "## FastSAC against SB3's SAC",
            "",
            "Both on the true team reward with the default human and full access, the same hyperparameters. "
            f"Difference: fastsac - sac of the means of each cell's last {LATE_EVALUATIONS} evaluations (the verdict), "
            "with a Welch 95% CI and the exact one-sided permutation p in its direction; the final evaluation and the "
            "mean over the curve beside it. Verdict: one is higher by the rule above, else they agree within seed "
            "noise.",
            "",
            "| env | SB3 SAC per seed | FastSAC per seed | SB3 SAC final | FastSAC final | difference, "
            f"last {LATE_EVALUATIONS} [95% CI] | p | final | curve mean | verdict |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for row in agreement:
            per_seed = [", ".join(f"{v:.0f}" for v in row["final_return"][m].values()) for m in ("sac", "fastsac")]
            means = [f"{row['mean'][m]:.0f} ± {row['std'][m]:.0f}" for m in ("sac", "fastsac")]
            lines.append(
                f"| {row['env_id']} | {per_seed[0]} | {per_seed[1]} | {means[0]} | {means[1]} | "
                f"{row['difference']:.0f}{_ci(*row['difference_ci95'])} | {_direction_p(row)} | {_readings_beside(row)} | "
                f"{_verdict_text(row['verdict'], row['ci_only'])} |"
            )
    methods = method_comparison(spec, df)
    if methods:
        lines += [
            "",
            "## The methods under Specified Orchestration",
            "",
            f"Difference: method - {spec.methods[0]} of the means of each cell's last {LATE_EVALUATIONS} evaluations "
            "(the verdict), with a Welch 95% CI (the runs of two methods are independent) and the exact one-sided "
            "permutation p in its direction; the final evaluation and the mean over the curve (every evaluation, "
            "averaged per seed, then over seeds) beside it. Minutes: a cell's wall time (training and evaluations).",
            "",
            f"| env | method | final return per seed | final (mean ± std) | last {LATE_EVALUATIONS} (mean) | mean over "
            f"the curve | minutes per cell | difference, last {LATE_EVALUATIONS} [95% CI] | p | final | curve mean | "
            "verdict |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for row in methods:
            per_seed = ", ".join(f"{v:.0f}" for v in row["final_return"].values())
            if row["difference"] is None:
                difference, p, beside, verdict = "", "", " | ", ""
            else:
                difference = f"{row['difference']:.0f}{_ci(*row['difference_ci95'])}"
                p, beside, verdict = _direction_p(row), _readings_beside(row), _verdict_text(row["verdict"], row["ci_only"])
            lines.append(
                f"| {row['env_id']} | {row['method']} | {per_seed} | {row['mean']:.0f} ± {row['std']:.0f} | "
                f"{row['late_mean']:.0f} | {row['curve_mean']:.0f} | {row['wall_seconds'] / 60:.0f} | {difference} | "
                f"{p} | {beside} | {verdict} |"
            )
    gap = bc_gap_closed(spec, df)
    if gap:
        lines += [
            "",
            "## Beyond the paper: a behaviour-cloned human after the budget",
            "",
            "The share of the gap between random human actions after the access budget (`partial_access`, the "
            "paper) and full access (`specified`) that the cloned human closes (`partial_access_bc`): "
            "(bc - random) / (full - random) of the mean returns, with Fieller's 95% CI (Welch-Satterthwaite, with "
            "the covariance of runs paired by common random numbers where the data shows them paired). Target: at "
            f"least {BC_GAP_TARGET:.0%}. The verdict reads each cell's mean over its last {LATE_EVALUATIONS} "
            "evaluations with the real human; the final evaluation and the curve mean are beside it, and the same "
            "readings of the training episodes (*as trained*: with the human who acted, after the budget random "
            "actions or the cloned human) give the second verdict.",
            "",
            "A share is a ratio: it means nothing where the gap itself, full - random, does not stand apart from 0. "
            "So the returns gained over random actions are given too, each with its CI (Welch, or paired where the "
            "runs are) and exact one-sided p; where full - random does not hold above 0 by the rule above, the "
            "verdict is inconclusive (no gap), whatever the share's CI says. Fieller's CI is unbounded there.",
            "",
        ]
        for row in gap:
            pairs = ", ".join(f"{k}: {'paired' if v else 'independent'}" for k, v in row["paired"].items())
            lines += [f"{row['env_id']}, {row['method']}: runs {pairs} (from the evaluations up to the budget step).", ""]
        lines += [
            "| env | method | protocol | reading | random after budget | cloned human after budget | full access "
            "| cloned - random [95% CI], p | full - random [95% CI], p | gap closed [95% CI] | verdict |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for row in gap:
            for protocol, entries in row["readings"].items():
                for reading, entry in entries.items():
                    if entry is None:
                        if reading == "late":
                            lines.append(
                                f"| {row['env_id']} | {row['method']} | {_PROTOCOL_LABELS[protocol]} | "
                                f"{_READING_LABELS[reading]} | | | | | | | not recorded |"
                            )
                        continue
                    cells = " | ".join(
                        f"{entry['returns'][c]['mean']:.0f} ± {entry['returns'][c]['std']:.0f} (n={entry['returns'][c]['n']})"
                        for c in ("partial_access", "partial_access_bc", "specified")
                    )
                    gains = " | ".join(
                        f"{d['effect']:.0f}{_ci(*d['ci95'])}"
                        + (f", p {d['p_greater']:.3f}" if np.isfinite(d["p_greater"]) else "")
                        + (" (paired)" if d["design"] == "paired" else "")
                        + (f" (min p {d['min_p']:.3f})" if d["min_p"] > ALPHA + _P_TOLERANCE else "")
                        for d in (entry["differences"][k] for k in ("bc_minus_random", "full_minus_random"))
                    )
                    share = f"{entry['gap_closed']:.0%}{_ci(*entry['gap_closed_ci95'], fmt='{:.0%}')}"
                    verdict = f"**{entry['verdict']}**" if reading == "late" else f"*alone: {entry['verdict']}*"
                    lines.append(
                        f"| {row['env_id']} | {row['method']} | {_PROTOCOL_LABELS[protocol]} | {_READING_LABELS[reading]} "
                        f"| {cells} | {gains} | {share} | {verdict} |"
                    )
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------- figures
def _save(fig, path: Path) -> list[Path]:
    """Write ``fig`` as PNG and PDF, then close it (pyplot keeps every open figure alive)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    written = []
    for suffix in (".png", ".pdf"):
        fig.savefig(path.with_suffix(suffix), dpi=120, bbox_inches="tight")  # no label cut off
        written.append(path.with_suffix(suffix))
    plt.close(fig)
    return written


def _band_lines(ax, band: dict[str, Any]) -> None:
    if "expert_ai" in band:
        ax.axhline(band["expert_ai"]["mean"], color="gray", ls="--", lw=0.8)
    ax.axhline(band["random_ai"]["mean"], color="gray", ls=":", lw=0.8)


def plot_figure4(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """Figure 4's layout: a row per env, a column per condition against specified."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = [(c, title) for c, title in FIGURE4_COLUMNS if c in spec.conditions]
    if not columns or "specified" not in spec.conditions:
        return []
    fig, axes = plt.subplots(len(spec.envs), len(columns), figsize=(4.5 * len(columns), 3.4 * len(spec.envs)), squeeze=False)
    for row, env_id in enumerate(spec.envs):
        for col, (condition, title) in enumerate(columns):
            ax = axes[row][col]
            for method in spec.methods:
                color = _METHOD_COLORS.get(method)
                plot_curves(ax, df, env_id, condition, method, color=color, label=f"{method}, {condition}")
                plot_curves(ax, df, env_id, "specified", method, color=color, ls=":", label=f"{method}, specified")
                if condition == "partial_access_bc":
                    plot_curves(ax, df, env_id, "partial_access", method, color=color, ls="--", label=f"{method}, random after")
                if condition != "specified":
                    as_trains = dict(color=color, ls="-.", lw=0.8, label=f"{method}, {condition}, as it trains")
                    plot_curves(ax, df, env_id, condition, method, column="training_return_mean", **as_trains)
            if _REFERENCE in spec.references:
                plot_curves(ax, df, env_id, "specified", _REFERENCE, color="gray", lw=1, label="SAC, true reward")
            _band_lines(ax, bands.get(env_id, {"random_ai": {"mean": np.nan}}))
            ax.set_title(f"{env_id}: {title}", fontsize=9)
            ax.set_xlabel("env steps")
            if col == 0:
                ax.set_ylabel("true team return (real human; -. as it trains)")
            ax.legend(fontsize=6)
    return _save(fig, path)


def _specified_panels(
    spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], path: Path, curves: list[tuple[str, dict]], title: str
) -> list[Path]:
    """A panel per env under Specified Orchestration: one curve per ``(method, style)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(spec.envs), figsize=(4.2 * len(spec.envs), 3.4), squeeze=False)
    for ax, env_id in zip(axes[0], spec.envs, strict=True):
        for method, style in curves:
            plot_curves(ax, df, env_id, "specified", method, **style)
        _band_lines(ax, bands.get(env_id, {"random_ai": {"mean": np.nan}}))
        ax.set_title(f"{env_id}: {title}", fontsize=9)
        ax.set_xlabel("env steps")
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("true team return (real human)")
    return _save(fig, path)


def plot_figure5(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """Figure 5's layout: a panel per env, the methods under Specified Orchestration.

    Not drawn for a grid with one curve there (one method, no reference): Figure 4 holds it.
    """
    curves = [(m, {"color": _METHOD_COLORS.get(m), "label": m}) for m in spec.methods]
    if _REFERENCE in spec.references:
        curves.append((_REFERENCE, {"color": "gray", "lw": 1, "label": "SAC, true reward"}))
    if "specified" not in spec.conditions or len(curves) < 2:
        return []
    return _specified_panels(spec, df, bands, path, curves, "Specified Orchestration")


def plot_references(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """A panel per env: the reference learners' curves (SB3 SAC and FastSAC), when the grid has both."""
    if not {"sac", "fastsac"} <= set(spec.references):
        return []
    curves = [
        ("sac", {"color": "gray", "label": "SB3 SAC"}),
        ("fastsac", {"color": "tab:purple", "ls": "--", "label": "FastSAC"}),
    ]
    return _specified_panels(spec, df, bands, path, curves, "true team reward")


def plot_aggregate(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], path: Path) -> list[Path]:
    """The normalised score per method and condition, on the verdicts' reading (each cell's mean
    over its last :data:`LATE_EVALUATIONS` evaluations), with the real human.

    A group pooling at least :data:`POOLED_IQM_MIN_RUNS` runs over two or more envs gets
    rliable's IQM with a 95% stratified-bootstrap CI; any other gets its mean with a 95%
    t-interval over its runs. Each label says which.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scores = _scores_by_group(normalised_readings(df, bands), "late")
    matrices = {f"{m}, {c}": mat for (m, c), per_env in sorted(scores.items()) if (mat := _matrix(per_env)) is not None}
    if not matrices:
        return []
    pooled = _iqm_ci({k: m for k, m in matrices.items() if _pools_enough(m)})
    est, names = {}, []
    for name, matrix in matrices.items():
        if name in pooled:
            est[name] = pooled[name]
            names.append(f"{name} (IQM, {matrix.size} runs)")
        else:
            runs = matrix.ravel()
            low, high = mean_interval(runs) if len(runs) > 1 else (np.nan, np.nan)
            est[name] = (float(runs.mean()), float(low), float(high))
            names.append(f"{name} (mean, n={len(runs)})")
    fig, ax = plt.subplots(figsize=(7.5, 0.45 * len(names) + 1.6))
    for i, (point, lo, hi) in enumerate(est.values()):
        ax.plot([lo, hi], [i, i], color="tab:blue", lw=6, alpha=0.5, solid_capstyle="butt")
        ax.plot([point], [i], "k|", ms=14)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.axvline(1.0, color="gray", ls="--", lw=0.8)
    ax.axvline(0.0, color="gray", ls=":", lw=0.8)
    ax.set_xlabel(
        f"normalised score, mean of each cell's last {LATE_EVALUATIONS} evaluations (0 random AI, 1 expert's AI half)\n"
        f"mean and 95% t-interval; IQM and 95% stratified bootstrap where >= {POOLED_IQM_MIN_RUNS} runs pool over envs",
        fontsize=8,
    )
    ax.set_title(f"{spec.name}: {', '.join(spec.envs)}", fontsize=9)
    return _save(fig, path)


def _strict_json(obj: Any) -> str:
    """``obj`` as strict JSON, which every parser reads: a number that is not defined (the NaN
    bounds of a CI from one seed) is ``null``, not Python's ``NaN``."""

    def defined(x: Any) -> Any:
        if isinstance(x, dict):
            return {k: defined(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [defined(v) for v in x]
        if isinstance(x, (float, np.floating)) and not np.isfinite(x):
            return None
        return x

    return json.dumps(defined(obj), indent=1, allow_nan=False) + "\n"


def render_report(spec: ExperimentSpec, df, bands: dict[str, dict[str, Any]], report_dir: str | Path) -> list[Path]:
    """Write ``results.csv``, the figures and ``claims.md`` from a results table; return the paths.

    :param spec: the grid.
    :param df: its results (:func:`collect_results`, or :func:`load_results` of a shipped table).
    :param bands: the team sanity band per env (:func:`sanity_bands`).
    :param report_dir: where to write.
    """
    report_dir = Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    csv = report_dir / "results.csv"
    df.to_csv(csv, index=False)
    written = [csv]
    written += plot_figure4(spec, df, bands, report_dir / "figure4")
    written += plot_figure5(spec, df, bands, report_dir / "figure5")
    written += plot_aggregate(spec, df, bands, report_dir / "aggregate")
    written += plot_references(spec, df, bands, report_dir / "references")
    claims = report_dir / "claims.md"
    claims.write_text(claims_markdown(spec, df, bands))
    written.append(claims)
    methods = method_comparison(spec, df)
    if methods:
        (report_dir / "methods.json").write_text(_strict_json(methods))
        written.append(report_dir / "methods.json")
    gap = bc_gap_closed(spec, df)
    if gap:
        (report_dir / "human_model_gap.json").write_text(_strict_json(gap))
        written.append(report_dir / "human_model_gap.json")
    return written


def write_report(
    spec: ExperimentSpec,
    out: str | Path,
    report_dir: str | Path | None = None,
    bands: dict[str, dict[str, Any]] | None = None,
) -> list[Path]:
    """The whole report of a grid's output folder; return the paths written.

    :param spec: the grid.
    :param out: its output folder (the cells' folders).
    :param bands: the team sanity band per env; default :func:`sanity_bands` (the package's band
        of each env that has one, every report's; another env's computed once and cached in
        ``report_dir/sanity_band.json``, which lists the bands the report used).
    :param report_dir: where to write (default: ``out``); it also caches the sanity bands. When
        it is another folder, each cell's ``config.json``, ``evaluations.json``, ``result.json``,
        final ``policy.zip`` and ``reevaluations.json`` (where it has them) are copied to
        ``report_dir/cells/<cell>/``: the provenance of every number, and a policy to re-evaluate.
        The copies are taken first and every number is read from them, so a cell that is still
        training cannot write an evaluation that the copy has and the report lacks.
    """
    out = Path(out)
    report_dir = Path(report_dir) if report_dir is not None else out
    report_dir.mkdir(parents=True, exist_ok=True)
    if bands is None:
        bands = sanity_bands(spec, report_dir / "sanity_band.json")
    if report_dir.resolve() == out.resolve():
        return render_report(spec, collect_results(spec, out), bands, report_dir)
    with tempfile.TemporaryDirectory(dir=report_dir) as snapshot:
        for cell in spec.cells():
            # result.json is written last: then these are final (a cell's policy exists once it finished)
            for name in ("result", "config", "evaluations", "policy", "reevaluations"):
                source = out / cell.key / CELL_FILES[name]
                if source.exists():
                    (Path(snapshot) / cell.key).mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(source, Path(snapshot) / cell.key / CELL_FILES[name])
        df = collect_results(spec, snapshot)
        written = render_report(spec, df, bands, report_dir)
        shutil.copytree(snapshot, report_dir / "cells", dirs_exist_ok=True)
    return written
